#include "robdvt/loop/modes/contact_controller.h"

#include <algorithm>
#include <cmath>

namespace robdvt {

ContactController::ContactController(const ControllerConfig& config)
    : config_(config),
      force_law_(ForceControllerType::kProposed, config.force_law),
      contact_filter_(config.contact_filter),
      stiffness_(config.stiffness_estimate) {}

void ContactController::setForceLaw(ForceControllerType type, double fundamental_gain) {
  if (engaged_) return;
  ForceLawParams params = config_.force_law;
  if (fundamental_gain > 0.0) params.fundamental_gain = fundamental_gain;
  force_law_ = ForceLaw(type, params);
}

void ContactController::engage(const PathPlan& plan, double s, double f_d, const ModeInputs& in) {
  const PathSample sample = plan.sample(s);
  const Eigen::Vector3d n_z = in.kinematics.pose.orientation * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d offset = in.kinematics.pose.position - shiftedPathPoint(sample);
  const ContactFilterParams& filter = config_.contact_filter;
  contact_filter_.reset(
      ContactEstablishmentFilter::clampForce(in.contact.f, filter.f_low, filter.f_high) /
      filter.f_high);
  // Where the Cartesian spring along n_z presses with the force the probe exerts now.
  double press = 0.0;
  if (in.contact.touching) {
    switch (force_law_.type()) {
      case ForceControllerType::kImpedance:
        press = in.contact.f / config_.impedance_axis_stiffness;
        break;
      case ForceControllerType::kImpedanceFeedForward:
        press = (in.contact.f - contact_filter_.alpha() * f_d) / config_.impedance_axis_stiffness;
        break;
      default:
        press = in.contact.f / config_.contact.stiffness[2];
    }
  }
  s_ = s;
  z_f_ = n_z.dot(offset) + press;
  z_f_engaged_ = z_f_;
  t_engaged_ = in.context.t;
  lateral_offset_ = offset - n_z * n_z.dot(offset);
  orientation_offset_ = Eigen::AngleAxisd(in.kinematics.pose.orientation * sample.orientation.conjugate());
  f_d_target_ = f_d;
  f_d_ = in.contact.touching ? in.contact.f : f_d;
  stiffness_.reset();
  hand_force_ = 0.0;
  engaged_ = true;
  landing_ = false;
}

Vector7d ContactController::torque(const PathPlan& plan, double s, double s_rate,
                                   const ModeInputs& in, ControllerStatus& status) {
  return torque(plan, s, s_rate, in, status, config_.contact);
}

Vector7d ContactController::torque(const PathPlan& plan, double s, double s_rate,
                                   const ModeInputs& in, ControllerStatus& status,
                                   const CartesianImpedanceGains& contact_gains) {
  const double dt = in.context.dt;
  s_ = s;
  const double ramp = config_.approach.max_force_rate * dt;
  const double f_d_step = std::clamp(f_d_target_ - f_d_, -ramp, ramp);
  f_d_ += f_d_step;
  e_f_ = in.contact.f - f_d_;
  const bool feed_forward = config_.tracking_law == TrackingLaw::kFeedForward;
  const double hand_force = feed_forward ? hand_force_ : 0.0;
  hand_force_ = 0.0;

  const PathSample sample = plan.sample(s);
  const Eigen::Vector3d n_z = in.kinematics.pose.orientation * Eigen::Vector3d::UnitZ();
  const double probe_depth = n_z.dot(in.kinematics.pose.position - shiftedPathPoint(sample));
  const double k_tissue = stiffness_.update(in.contact.f, probe_depth, dt);
  const double alpha = contact_filter_.update(in.contact.f, dt);
  CartesianImpedanceGains gains = contact_gains;
  Vector6d feed_forward_wrench = Vector6d::Zero();  // wrench on the environment, B
  if (isImpedanceController(force_law_.type())) {
    // Baselines after Dyck et al. 2022 with Huang et al.'s parameters: a soft spring along n_z
    // (impedance_axis_stiffness, 100 N/m) towards the path pushed impedance_offset (6 mm) into
    // the skin, its reference moving there at v_0. The plain impedance has no force input: its
    // set-point is its reference, placed f_d / K_z deeper so that the spring alone presses f_d
    // on a surface at the path (f = f_d + K_z (offset − indentation) at rest). The feed-forward
    // variant presses f_d along n_z instead, faded in with the contact filter α (so it uses the
    // F/T), towards the offset path.
    double depth = config_.impedance_offset;
    if (force_law_.type() == ForceControllerType::kImpedance) {
      depth += f_d_ / config_.impedance_axis_stiffness;
    } else {
      feed_forward_wrench.head<3>() = alpha * f_d_ * n_z;
    }
    gains.stiffness[2] = config_.impedance_axis_stiffness;
    gains.damping[2] = 2.0 * 0.8 * std::sqrt(config_.impedance_axis_stiffness);
    v_f_ = std::clamp((depth - z_f_) / dt, -config_.approach_speed, config_.approach_speed);
  } else {
    double v_prime = force_law_.velocity(e_f_);  // Eq. 2–3
    if (feed_forward) v_prime += forceRateFeedForward(f_d_step / dt, k_tissue, gains.stiffness[2]);
    v_f_ = blendedForceVelocity(alpha, v_prime, config_.approach_speed);  // Eq. 4–5
    feed_forward_wrench.head<3>() -= hand_force * n_z;
  }
  z_f_ += v_f_ * dt;
  if (landing_ && in.contact.f >= f_d_) landing_ = false;  // the landing reached f_d once
  if (landing_ && config_.landing_law == LandingLaw::kSpringLead &&
      !isImpedanceController(force_law_.type())) {
    const double probe_speed = n_z.dot(in.kinematics.twist.head<3>());
    z_f_ = springLeadDepth(z_f_, probe_depth, probe_speed, v_f_, in.contact.f, f_d_,
                           config_.contact_filter.f_low, gains.stiffness[2]);
  }

  // Continuity offsets from engage(), removed at bounded speeds.
  const double elapsed = in.context.t - t_engaged_;
  const double lateral = lateral_offset_.norm();
  const double lateral_left = std::max(0.0, lateral - config_.approach.offset_speed * elapsed);
  const Eigen::Vector3d lateral_now =
      lateral > 0.0 ? Eigen::Vector3d(lateral_offset_ * (lateral_left / lateral)) : Eigen::Vector3d::Zero();
  const Eigen::Vector3d lateral_rate =
      lateral_left > 0.0 ? Eigen::Vector3d(-config_.approach.offset_speed / lateral * lateral_offset_)
                         : Eigen::Vector3d::Zero();
  const double angle_left = std::max(
      0.0, orientation_offset_.angle() - config_.approach.offset_angular_speed * elapsed);
  const Eigen::Quaterniond offset_now(Eigen::AngleAxisd(angle_left, orientation_offset_.axis()));
  const Eigen::Vector3d angular_offset_rate =
      angle_left > 0.0 ? Eigen::Vector3d(-config_.approach.offset_angular_speed * orientation_offset_.axis())
                       : Eigen::Vector3d::Zero();

  CartesianImpedanceInput input;
  input.jacobian = &in.kinematics.jacobian;
  input.current = in.kinematics.pose;
  input.twist = in.kinematics.twist;
  const Eigen::Vector3d path_offset_rate =
      sample.orientation * Eigen::Vector3d(0.0, path_offset_rate_.x(), path_offset_rate_.y());
  input.desired.position = shiftedPathPoint(sample) + n_z * z_f_ + lateral_now;
  input.desired.orientation = offset_now * sample.orientation;
  input.desired_twist.head<3>() =
      sample.position_ds * s_rate + n_z * v_f_ + lateral_rate + path_offset_rate;
  input.desired_twist.tail<3>() = offset_now * (sample.angular_rate_ds * s_rate) + angular_offset_rate;
  input.q = in.state.q;
  input.dq = in.state.dq;
  input.q_nullspace = plan.postureAt(s);
  input.coriolis = in.kinematics.coriolis;
  input.nullspace_bias = limitAvoidanceTorque(in.state.q, pandaJointRange(), config_.limit_avoidance);
  const CartesianImpedanceOutput output = cartesianImpedanceTorque(input, gains);

  status.s = s;
  status.f_d = f_d_;
  status.e_f = e_f_;
  status.reference = input.desired;
  status.pose_error = output.pose_error;
  status.alpha = alpha;
  status.v_f = v_f_;
  status.tissue_stiffness = k_tissue;
  return output.torque + in.kinematics.jacobian.transpose() * feed_forward_wrench;
}

}  // namespace robdvt
