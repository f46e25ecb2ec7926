#include "robdvt/sim/tissue_contact.h"

#include <algorithm>
#include <cmath>

#include "robdvt/sim/phantom.h"
#include "robdvt/sim/phantom_spec.h"

namespace robdvt {
namespace {

// The probe's TCP pose and twist in the phantom's frame A, the twist relative to the tissue.
struct ProbeInPhantom {
  Eigen::Vector3d position;
  Eigen::Matrix3d rotation;
  Vector6d twist;
};

ProbeInPhantom probeInPhantom(const Eigen::Vector3d& p_B, const Eigen::Matrix3d& R_B_P,
                              const Vector6d& twist, const PhantomPose& phantom,
                              const Eigen::Matrix3d& R_B_A) {
  const Eigen::Vector3d from_origin = p_B - phantom.T_B_A.position;
  const Eigen::Vector3d tissue_velocity =
      phantom.twist.head<3>() + phantom.twist.tail<3>().cross(from_origin);
  ProbeInPhantom probe;
  probe.position = R_B_A.transpose() * from_origin;
  probe.rotation = R_B_A.transpose() * R_B_P;
  probe.twist.head<3>() = R_B_A.transpose() * (twist.head<3>() - tissue_velocity);
  probe.twist.tail<3>() = R_B_A.transpose() * (twist.tail<3>() - phantom.twist.tail<3>());
  return probe;
}

void forceToWorld(const Eigen::Matrix3d& R_B_A, TissueContactState& state) {
  state.force = R_B_A * state.force;
  state.torque = R_B_A * state.torque;
}

}  // namespace

TissueLaw tissueLaw(const PhantomSpec& spec) {
  TissueLaw law;
  law.stiffness = spec.arm.stiffness;
  law.damping = spec.arm.damping;
  if (!spec.plant.ideal) {
    law.growth = spec.tissue.growth;
    law.relaxation_fraction = spec.tissue.relaxation.fraction;
    law.relaxation_time = spec.tissue.relaxation.time_constant;
  }
  return law;
}

double baseStiffness(const TissueLaw& law) {
  return law.stiffness - law.growth * kStiffnessReferenceForce;
}

double elasticForce(const TissueLaw& law, double indentation) {
  const double k0 = baseStiffness(law);
  if (law.growth == 0.0) return k0 * indentation;
  return k0 * std::expm1(law.growth * indentation) / law.growth;
}

double tangentStiffness(const TissueLaw& law, double indentation) {
  return baseStiffness(law) * std::exp(law.growth * indentation);
}

double indentationAtForce(const TissueLaw& law, double force) {
  const double k0 = baseStiffness(law);
  if (law.growth == 0.0) return force / k0;
  return std::log1p(law.growth * force / k0) / law.growth;
}

TissueContact::TissueContact(const Phantom& phantom, const TissueContactParams& params)
    : phantom_(phantom),
      params_(params),
      relaxation_ratio_(params.law.relaxation_fraction / (1.0 - params.law.relaxation_fraction)) {
  constexpr int nx = TissueContactState::kPointsX;
  constexpr int ny = TissueContactState::kPointsY;
  for (int ix = 0; ix < nx; ++ix) {
    for (int iy = 0; iy < ny; ++iy) {
      const double x = params_.face_length_x * (static_cast<double>(ix) / (nx - 1) - 0.5);
      const double y = params_.face_length_y * (static_cast<double>(iy) / (ny - 1) - 0.5);
      face_points_[ix * ny + iy] = Eigen::Vector3d(x, y, 0.0);
    }
  }
}

void TissueContact::measure(const Eigen::Vector3d& p_B, const Eigen::Matrix3d& R_B_P,
                            const Vector6d& twist, Geometry& geometry,
                            TissueContactState& state) const {
  constexpr int n = TissueContactState::kPoints;
  geometry.deepest = 0;
  geometry.total_indentation = 0.0;
  for (int i = 0; i < n; ++i) {
    geometry.offsets[i] = R_B_P * face_points_[i];
    const Eigen::Vector3d point = p_B + geometry.offsets[i];
    geometry.normals[i] = phantom_.surfaceNormal(point.x(), point.y());
    const double depth =
        (phantom_.surfaceHeight(point.x(), point.y()) - point.z()) * geometry.normals[i].z();
    state.point_indentation[i] = depth;
    if (depth > state.point_indentation[geometry.deepest]) geometry.deepest = i;
    geometry.total_indentation += std::max(depth, 0.0);
  }
  state.force.setZero();
  state.torque.setZero();
  state.indentation = std::max(state.point_indentation[geometry.deepest], 0.0);
  state.in_contact = state.indentation > 0.0;
  state.normal_force = 0.0;
  state.elastic_force = 0.0;
  state.stiffness_scale = 1.0;
  geometry.indentation_rate = 0.0;
  if (!state.in_contact) return;

  const Eigen::Vector3d deepest_point = p_B + geometry.offsets[geometry.deepest];
  state.stiffness_scale = phantom_.stiffnessScale(deepest_point.x(), deepest_point.y());
  state.elastic_force = state.stiffness_scale * elasticForce(params_.law, state.indentation);
  const Eigen::Vector3d deepest_velocity =
      twist.head<3>() + twist.tail<3>().cross(geometry.offsets[geometry.deepest]);
  geometry.indentation_rate = -deepest_velocity.dot(geometry.normals[geometry.deepest]);
}

void TissueContact::distribute(const Geometry& geometry, const Vector6d& twist,
                               TissueContactState& state) const {
  const Eigen::Vector3d velocity = twist.head<3>();
  const Eigen::Vector3d angular_velocity = twist.tail<3>();
  for (int i = 0; i < TissueContactState::kPoints; ++i) {
    const double share = std::max(state.point_indentation[i], 0.0) / geometry.total_indentation;
    if (share <= 0.0) continue;
    const double point_normal_force = state.normal_force * share;
    const Eigen::Vector3d& normal = geometry.normals[i];
    const Eigen::Vector3d point_velocity = velocity + angular_velocity.cross(geometry.offsets[i]);
    const Eigen::Vector3d slip = point_velocity - point_velocity.dot(normal) * normal;
    const double slip_speed = slip.norm();
    Eigen::Vector3d point_force = point_normal_force * normal;
    if (slip_speed > 0.0) {
      const double friction_scale = std::min(1.0, slip_speed / params_.friction_velocity);
      point_force -= params_.friction * point_normal_force * friction_scale * slip / slip_speed;
    }
    state.force += point_force;
    state.torque += geometry.offsets[i].cross(point_force);
  }
}

void TissueContact::compute(const Eigen::Vector3d& p_B, const Eigen::Matrix3d& R_B_P,
                            const Vector6d& twist, TissueContactState& state) const {
  Geometry geometry;
  measure(p_B, R_B_P, twist, geometry, state);
  state.relaxing_force = 0.0;
  if (!state.in_contact) return;
  state.normal_force =
      std::max(0.0, state.elastic_force + params_.law.damping * geometry.indentation_rate);
  distribute(geometry, twist, state);
}

void TissueContact::compute(const Eigen::Vector3d& p_B, const Eigen::Matrix3d& R_B_P,
                            const Vector6d& twist, double dt, TissueMemory& memory,
                            TissueContactState& state) const {
  Geometry geometry;
  measure(p_B, R_B_P, twist, geometry, state);
  const double decay = std::exp(-dt / params_.law.relaxation_time);
  memory.relaxing_force =
      decay * memory.relaxing_force + relaxation_ratio_ * (state.elastic_force - memory.elastic_force);
  memory.elastic_force = state.elastic_force;
  state.relaxing_force = memory.relaxing_force;
  if (!state.in_contact) return;
  state.normal_force =
      std::max(0.0, state.elastic_force + memory.relaxing_force +
                        params_.law.damping * geometry.indentation_rate);
  distribute(geometry, twist, state);
}

void TissueContact::compute(const Eigen::Vector3d& p_B, const Eigen::Matrix3d& R_B_P,
                            const Vector6d& twist, const PhantomPose& phantom,
                            TissueContactState& state) const {
  if (phantom.atRest()) return compute(p_B, R_B_P, twist, state);
  const Eigen::Matrix3d R_B_A = phantom.T_B_A.orientation.toRotationMatrix();
  const ProbeInPhantom probe = probeInPhantom(p_B, R_B_P, twist, phantom, R_B_A);
  compute(probe.position, probe.rotation, probe.twist, state);
  forceToWorld(R_B_A, state);
}

void TissueContact::compute(const Eigen::Vector3d& p_B, const Eigen::Matrix3d& R_B_P,
                            const Vector6d& twist, double dt, TissueMemory& memory,
                            const PhantomPose& phantom, TissueContactState& state) const {
  if (phantom.atRest()) return compute(p_B, R_B_P, twist, dt, memory, state);
  const Eigen::Matrix3d R_B_A = phantom.T_B_A.orientation.toRotationMatrix();
  const ProbeInPhantom probe = probeInPhantom(p_B, R_B_P, twist, phantom, R_B_A);
  compute(probe.position, probe.rotation, probe.twist, dt, memory, state);
  forceToWorld(R_B_A, state);
}

void TissueContact::relax(const TissueContactState& state, TissueMemory& memory) {
  memory.elastic_force = state.elastic_force;
  memory.relaxing_force = 0.0;
}

}  // namespace robdvt
