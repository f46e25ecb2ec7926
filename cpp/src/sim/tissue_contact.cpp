#include "robdvt/sim/tissue_contact.h"

#include <algorithm>

#include "robdvt/sim/phantom.h"

namespace robdvt {

TissueContact::TissueContact(const Phantom& phantom, const TissueContactParams& params)
    : phantom_(phantom), params_(params) {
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

void TissueContact::compute(const Eigen::Vector3d& p_B, const Eigen::Matrix3d& R_B_P,
                            const Vector6d& twist, TissueContactState& state) const {
  constexpr int n = TissueContactState::kPoints;
  std::array<Eigen::Vector3d, n> offsets;   // face point relative to the TCP, in B
  std::array<Eigen::Vector3d, n> normals;   // outward skin normal under each point
  int deepest = 0;
  double total_indentation = 0.0;
  for (int i = 0; i < n; ++i) {
    offsets[i] = R_B_P * face_points_[i];
    const Eigen::Vector3d point = p_B + offsets[i];
    normals[i] = phantom_.surfaceNormal(point.x(), point.y());
    const double depth = (phantom_.surfaceHeight(point.x(), point.y()) - point.z()) * normals[i].z();
    state.point_indentation[i] = depth;
    if (depth > state.point_indentation[deepest]) deepest = i;
    total_indentation += std::max(depth, 0.0);
  }
  state.force.setZero();
  state.torque.setZero();
  state.indentation = std::max(state.point_indentation[deepest], 0.0);
  state.in_contact = state.indentation > 0.0;
  state.normal_force = 0.0;
  if (!state.in_contact) return;

  const Eigen::Vector3d velocity = twist.head<3>();
  const Eigen::Vector3d angular_velocity = twist.tail<3>();
  const Eigen::Vector3d deepest_velocity = velocity + angular_velocity.cross(offsets[deepest]);
  const double indentation_rate = -deepest_velocity.dot(normals[deepest]);
  state.normal_force = std::max(
      0.0, params_.stiffness * state.indentation + params_.damping * indentation_rate);

  for (int i = 0; i < n; ++i) {
    const double share = std::max(state.point_indentation[i], 0.0) / total_indentation;
    if (share <= 0.0) continue;
    const double point_normal_force = state.normal_force * share;
    const Eigen::Vector3d point_velocity = velocity + angular_velocity.cross(offsets[i]);
    const Eigen::Vector3d slip = point_velocity - point_velocity.dot(normals[i]) * normals[i];
    const double slip_speed = slip.norm();
    Eigen::Vector3d point_force = point_normal_force * normals[i];
    if (slip_speed > 0.0) {
      const double friction_scale = std::min(1.0, slip_speed / params_.friction_velocity);
      point_force -= params_.friction * point_normal_force * friction_scale * slip / slip_speed;
    }
    state.force += point_force;
    state.torque += offsets[i].cross(point_force);
  }
}

}  // namespace robdvt
