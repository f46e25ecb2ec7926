#include "robdvt/loop/modes/move_mode.h"

#include <algorithm>

#include "robdvt/loop/faults.h"

namespace robdvt {

void MoveMode::enter(const ModeInputs& in, const Pose& target, double max_speed,
                     ControllerStatus& status) {
  target_ = target;
  max_speed_ = max_speed;
  done_ = false;
  if (in.contact.touching) {
    motion_.startLift(in, config_.approach.hover_height, config_.safety.max_scan_speed);
    phase_ = ModePhase::kLiftOff;
  } else {
    motion_.startTransit(in, target_, max_speed_, in.state.q);
    phase_ = ModePhase::kTransit;
  }
  status.phase = phase_;
  status.motion_done = false;
}

Vector7d MoveMode::run(const ModeInputs& in, ControllerStatus& status, ModeRequest& request) {
  const Vector7d torque = motion_.torque(in, status);
  if (!done_ && motion_.arrived(in)) {
    if (phase_ == ModePhase::kLiftOff) {
      motion_.startTransit(in, target_, max_speed_, in.state.q);
      phase_ = ModePhase::kTransit;
    } else {
      done_ = true;
    }
  } else if (!done_ && motion_.overdue(in.context.t)) {
    request.stop_flags |= kFaultNotArrived;
  }
  status.phase = phase_;
  status.motion_done = done_;
  return torque;
}

void RetractMode::enter(const ModeInputs& in, ControllerStatus& status,
                        FreeSpaceMotion::Unloading unloading) {
  const double retract = config_.safety.retract_distance;
  const Eigen::Vector3d n_z = in.kinematics.pose.orientation * Eigen::Vector3d::UnitZ();
  goal_ = {in.kinematics.pose.position - retract * n_z, in.kinematics.pose.orientation};
  const double off_the_skin = std::max(in.contact.f, 0.0) / config_.move.stiffness[2] +
                              config_.approach.hover_height;
  motion_.startLift(in, std::min(retract, off_the_skin), config_.safety.max_scan_speed, unloading);
  lifting_ = off_the_skin < retract;
  done_ = false;
  status.phase = ModePhase::kRetract;
  status.motion_done = false;
}

Vector7d RetractMode::run(const ModeInputs& in, ControllerStatus& status, ModeRequest& request) {
  const Vector7d torque = motion_.torque(in, status);
  if (!done_ && motion_.arrived(in)) {
    if (lifting_) {
      motion_.startTransit(in, goal_, 0.0, in.state.q);
      lifting_ = false;
    } else {
      done_ = true;
    }
  } else if (!done_ && motion_.overdue(in.context.t)) {
    request.stop_flags |= kFaultNotArrived;
  }
  status.phase = ModePhase::kRetract;
  status.motion_done = done_;
  return torque;
}

}  // namespace robdvt
