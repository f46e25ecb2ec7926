#include "robdvt/loop/modes/free_space_motion.h"

#include <algorithm>
#include <cmath>

#include "robdvt/robot/panda_limits.h"

namespace robdvt {

void FreeSpaceMotion::startTransit(const ModeInputs& in, const Pose& goal, double max_speed,
                                   const Vector7d& q_goal) {
  MotionLimits limits = config_.move_limits;
  if (max_speed > 0.0) limits.max_linear_speed = std::min(max_speed, limits.max_linear_speed);
  // The posture goes from q to q_goal with the transit's time law: slow enough for every joint.
  for (int j = 0; j < kDof; ++j) {
    limits.min_duration = std::max(
        limits.min_duration, minJerkDuration(std::abs(q_goal[j] - in.state.q[j]),
                                             limits.max_posture_joint_speed * kPandaDqMax[j]));
  }
  transit_.start(in.context.t, in.kinematics.pose, goal, limits);
  kind_ = Kind::kTransit;
  q_from_ = in.state.q;
  q_goal_ = q_goal;
}

void FreeSpaceMotion::startLift(const ModeInputs& in, double distance, double speed,
                                Unloading unloading) {
  const Eigen::Vector3d n_z = in.kinematics.pose.orientation * Eigen::Vector3d::UnitZ();
  Pose start = in.kinematics.pose;
  if (unloading == Unloading::kGradual) {
    start.position += n_z * (std::max(in.contact.f, 0.0) / config_.move.stiffness[2]);
  }
  const Eigen::Vector3d goal = in.kinematics.pose.position - distance * n_z;
  lift_.start(in.context.t, start, goal, kReferenceSpeedMargin * speed,
              config_.approach.lift_acceleration);
  kind_ = Kind::kLift;
  q_from_ = in.state.q;
  q_goal_ = in.state.q;
}

Vector7d FreeSpaceMotion::torque(const ModeInputs& in, ControllerStatus& status) {
  CartesianImpedanceInput input;
  input.jacobian = &in.kinematics.jacobian;
  input.current = in.kinematics.pose;
  input.twist = in.kinematics.twist;
  if (kind_ == Kind::kTransit) {
    transit_.sample(in.context.t, input.desired, input.desired_twist);
    input.q_nullspace = q_from_ + transit_.progress(in.context.t) * (q_goal_ - q_from_);
  } else {
    lift_.sample(in.context.t, input.desired, input.desired_twist);
    input.q_nullspace = q_goal_;
  }
  input.q = in.state.q;
  input.dq = in.state.dq;
  input.coriolis = in.kinematics.coriolis;
  input.nullspace_bias = limitAvoidanceTorque(in.state.q, pandaJointRange(), config_.limit_avoidance);
  const CartesianImpedanceOutput output = cartesianImpedanceTorque(input, config_.move);
  status.reference = input.desired;
  status.pose_error = output.pose_error;
  return output.torque;
}

bool FreeSpaceMotion::referenceFinished(double t) const {
  return kind_ == Kind::kTransit ? transit_.finished(t) : lift_.finished(t);
}

Pose FreeSpaceMotion::goal() const { return kind_ == Kind::kTransit ? transit_.goal() : lift_.goal(); }

bool FreeSpaceMotion::arrived(const ModeInputs& in) const {
  if (!referenceFinished(in.context.t)) return false;
  const Pose target = goal();
  return (in.kinematics.pose.position - target.position).norm() <= config_.safety.arrival_position &&
         orientationErrorAngle(in.kinematics.pose.orientation, target.orientation) <=
             config_.safety.arrival_orientation;
}

bool FreeSpaceMotion::overdue(double t) const {
  return referenceFinished(t - config_.safety.arrival_timeout);
}

}  // namespace robdvt
