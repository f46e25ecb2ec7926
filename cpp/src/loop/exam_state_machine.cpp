#include "robdvt/loop/exam_state_machine.h"

#include <algorithm>

#include "robdvt/control/payload_compensation.h"
#include "robdvt/core/low_pass.h"
#include "robdvt/loop/faults.h"

namespace robdvt {

ExamStateMachine::ExamStateMachine(const ControllerConfig& config)
    : config_(config),
      supervisor_(config_),
      motion_(config_),
      contact_(config_),
      approach_(config_, motion_, contact_),
      hold_(config_, ExamMode::kHold),
      fault_(config_, ExamMode::kFault),
      move_(config_, motion_),
      retract_(config_, motion_),
      land_(config_, approach_),
      sweep_(config_, approach_, contact_),
      interact_(config_, approach_, contact_),
      tare_(config_, ft_offset_),
      path_offset_(config_.path_offset) {}

void ExamStateMachine::wantPathOffset(const PathOffsetRequest& request) {
  if (!path_offset_.want(Eigen::Vector2d(request.lateral, request.depth), request.clears)) {
    ++status_.stale_path_offsets;
  }
}

void ExamStateMachine::clearPathOffset() {
  path_offset_.clear();
  contact_.setPathOffset(path_offset_.offset(), path_offset_.rate());
  status_.path_offset = path_offset_.offset();
  status_.path_offset_clears = path_offset_.clears();
}

ContactReading ExamStateMachine::readContact(const RobotState& state,
                                             const TickKinematics& kinematics) const {
  // S and P share their axes (models/panda): the z component is the force along +z_P.
  ContactReading reading;
  reading.compensated = environmentWrench(
      state.ft_wrench_S, kinematics.pose.orientation.toRotationMatrix(), config_.payload);
  const Vector6d wrench = reading.compensated - ft_offset_;
  reading.f = wrench[2];
  reading.force_norm = wrench.head<3>().norm();
  reading.touching = reading.force_norm > config_.contact_filter.f_low;
  reading.force_P = wrench.head<3>();
  reading.external_force = external_force_;
  return reading;
}

void ExamStateMachine::filterExternalForce(const TickContext& context, const RobotState& state) {
  const Eigen::Vector3d estimate = state.O_F_ext_hat_K.head<3>();
  if (!estimate.allFinite()) return;  // a non-finite state faults; the filter keeps its value
  external_force_ += lowPassGain(config_.tare.contact_bandwidth, context.dt) *
                     (estimate - external_force_);
}

bool ExamStateMachine::refusesTare(const ModeInputs& in) const {
  const bool leaving = active_->mode() == ExamMode::kRetract && !status_.motion_done;
  return active_->inContactPhase() || active_->usesPath() || leaving;
}

void ExamStateMachine::observe(const ModeInputs& in) {
  status_.f = in.contact.f;
  status_.e_f = in.contact.f - status_.f_d;
  status_.probe_speed = in.kinematics.twist.head<3>().norm();
  status_.joint_limit_distance = nearestJointLimit(in.state.q, pandaJointRange()).distance;
  const bool planned = in.context.plan != nullptr && !in.context.plan->empty();
  status_.probe_flipped = planned && in.context.plan->flipped;
  status_.scan_speed_limit = planned ? in.context.plan->speedLimitAt(status_.s) : 0.0;
  status_.pedal_pressed = in.context.pedal_pressed;
  status_.interaction_force.setZero();
}

void ExamStateMachine::enterHold(HoldMode& mode, const ModeInputs& in) {
  contact_.disengage();
  mode.enter(in, status_);
  active_ = &mode;
  status_.mode = mode.mode();
}

void ExamStateMachine::enterRetract(const ModeInputs& in, std::int32_t flags) {
  contact_.disengage();
  clearPathOffset();
  retract_.enter(in, status_,
                 (flags & kFaultForceLimit) ? FreeSpaceMotion::Unloading::kAtOnce
                                            : FreeSpaceMotion::Unloading::kGradual);
  active_ = &retract_;
  status_.mode = ExamMode::kRetract;
}

void ExamStateMachine::start(const TickContext& context, const RobotState& state,
                             const TickKinematics& kinematics) {
  status_ = ControllerStatus{};
  if (state.O_F_ext_hat_K.allFinite()) external_force_ = state.O_F_ext_hat_K.head<3>();
  const ContactReading contact = readContact(state, kinematics);
  const ModeInputs in{context, state, kinematics, contact};
  observe(in);
  enterHold(hold_, in);
}

void ExamStateMachine::accept(const TickContext& context, const ExamCommand& command,
                              const RobotState& state, const TickKinematics& kinematics) {
  if (status_.mode == ExamMode::kFault && command.mode != ExamMode::kHold) return;
  if (fault_unacknowledged_ && command.mode != ExamMode::kHold &&
      command.mode != ExamMode::kRetract) {
    return;
  }
  const ContactReading contact = readContact(state, kinematics);
  const ModeInputs in{context, state, kinematics, contact};
  status_.last_command_id = command.command_id;
  if (command.mode == ExamMode::kHold) fault_unacknowledged_ = false;
  if (!fault_unacknowledged_) status_.fault_flags = 0;
  if (command.sets_controller && !contact_.engaged()) {
    contact_.setForceLaw(command.controller, command.controller_gain);
    status_.controller = contact_.forceLaw();
  }
  const bool needs_path = command.mode == ExamMode::kLand || command.mode == ExamMode::kSweep ||
                          command.mode == ExamMode::kInteract;
  if (needs_path && (context.plan == nullptr || context.plan->empty())) {
    status_.fault_flags |= kFaultNoPath;
    return;
  }
  // The new mode's reference starts at the probe: no stale tracking error.
  status_.pose_error.setZero();
  switch (command.mode) {
    case ExamMode::kHold:
      enterHold(hold_, in);
      break;
    case ExamMode::kMove:
      contact_.disengage();
      move_.enter(in, command.target, command.max_speed, status_);
      active_ = &move_;
      break;
    case ExamMode::kLand:
      land_.enter(*context.plan, std::clamp(command.s_start, 0.0, 1.0), command.f_d, in, status_);
      active_ = &land_;
      break;
    case ExamMode::kSweep:
      sweep_.enter(*context.plan, std::clamp(command.s_start, 0.0, 1.0),
                   std::clamp(command.s_end, 0.0, 1.0), command.v_s, command.f_d, in, status_);
      active_ = &sweep_;
      break;
    case ExamMode::kInteract:
      interact_.enter(*context.plan, std::clamp(command.s_start, 0.0, 1.0), command.f_d,
                      command.detent, active_ == &interact_, in, status_);
      active_ = &interact_;
      break;
    case ExamMode::kRetract:
      enterRetract(in);
      break;
    case ExamMode::kTare:
      if (refusesTare(in)) {
        status_.fault_flags |= kFaultTareInContact;
        return;
      }
      contact_.disengage();
      tare_.enter(in, status_);
      active_ = &tare_;
      break;
    default:
      return;
  }
  status_.mode = active_->mode();
}

void ExamStateMachine::fault(std::int32_t flags, const TickContext& context,
                             const RobotState& state, const TickKinematics& kinematics) {
  const ContactReading contact = readContact(state, kinematics);
  const ModeInputs in{context, state, kinematics, contact};
  status_.fault_flags |= flags;
  fault_unacknowledged_ = true;
  enterHold(fault_, in);
}

bool ExamStateMachine::react(std::int32_t flags, const ModeInputs& in) {
  if (flags == kFaultNone) return false;
  status_.fault_flags |= flags;
  fault_unacknowledged_ = true;
  const ExamMode mode = active_->mode();
  if (mode == ExamMode::kFault) {
    // Holding after a fault: only a force above the ceiling moves the probe (away).
    if (!(flags & kFaultForceLimit)) return false;
    enterRetract(in, flags);
    return true;
  }
  if (mode == ExamMode::kRetract) {
    // Already leaving: a force or joint-limit finding keeps it leaving; anything else stops.
    if (!(flags & ~(kFaultForceLimit | kFaultJointLimit | kFaultTracking))) return false;
    enterHold(fault_, in);
    return true;
  }
  const bool near_contact = active_->inContactPhase() || active_->usesPath() || in.contact.touching;
  if ((flags & (kFaultWorkspace | kFaultNonFiniteCommand | kFaultNonFiniteState)) ||
      !near_contact) {
    enterHold(fault_, in);
  } else {
    enterRetract(in, flags);
  }
  return true;
}

Vector7d ExamStateMachine::torque(const TickContext& context, const RobotState& state,
                                  const TickKinematics& kinematics) {
  filterExternalForce(context, state);
  path_offset_.step(context.dt);
  contact_.setPathOffset(path_offset_.offset(), path_offset_.rate());
  status_.path_offset = path_offset_.offset();
  const ContactReading contact = readContact(state, kinematics);
  const ModeInputs in{context, state, kinematics, contact};
  observe(in);
  ModeRequest request;
  Vector7d torque = active_->run(in, status_, request);
  const std::int32_t violated = supervisor_.check(*active_, in, status_) | request.stop_flags;
  if (react(violated, in)) {
    ModeRequest ignored;
    torque = active_->run(in, status_, ignored);
  }
  status_.mode = active_->mode();
  status_.ft_offset = ft_offset_;
  return torque;
}

}  // namespace robdvt
