#include "robdvt/loop/exam_state_machine.h"

#include "robdvt/control/cartesian_impedance.h"
#include "robdvt/control/joint_impedance.h"

namespace robdvt {

ExamStateMachine::ExamStateMachine(const ControllerConfig& config) : config_(config) {}

void ExamStateMachine::holdHere(ExamMode mode, const RobotState& state,
                                const TickKinematics& kinematics) {
  status_.mode = mode;
  status_.motion_done = true;
  status_.reference = kinematics.pose;
  q_hold_ = state.q;
}

void ExamStateMachine::start(const RobotState& state, const TickKinematics& kinematics) {
  status_ = ControllerStatus{};
  holdHere(ExamMode::kHold, state, kinematics);
}

void ExamStateMachine::accept(double t, const ExamCommand& command, const RobotState& state,
                              const TickKinematics& kinematics) {
  if (status_.mode == ExamMode::kFault && command.mode != ExamMode::kHold) return;
  status_.last_command_id = command.command_id;
  switch (command.mode) {
    case ExamMode::kMove: {
      MotionLimits limits = config_.move_limits;
      if (command.max_speed > 0.0) {
        limits.max_linear_speed = std::min(command.max_speed, limits.max_linear_speed);
      }
      move_reference_.start(t, kinematics.pose, command.target, limits);
      q_nullspace_ = state.q;
      status_.mode = ExamMode::kMove;
      status_.motion_done = false;
      status_.fault_flags = 0;
      break;
    }
    case ExamMode::kHold:
      status_.fault_flags = 0;
      holdHere(ExamMode::kHold, state, kinematics);
      break;
    default:
      // Modes the bridge does not yet admit never reach the tick; stay where we are.
      break;
  }
}

void ExamStateMachine::fault(std::int32_t flags, const RobotState& state,
                             const TickKinematics& kinematics) {
  status_.fault_flags |= flags;
  holdHere(ExamMode::kFault, state, kinematics);
}

Vector7d ExamStateMachine::torque(double t, const RobotState& state,
                                  const TickKinematics& kinematics) {
  if (status_.mode == ExamMode::kMove) {
    CartesianImpedanceInput input;
    input.jacobian = &kinematics.jacobian;
    input.current = kinematics.pose;
    input.twist = kinematics.twist;
    move_reference_.sample(t, input.desired, input.desired_twist);
    input.q = state.q;
    input.dq = state.dq;
    input.q_nullspace = q_nullspace_;
    input.coriolis = kinematics.coriolis;
    const CartesianImpedanceOutput output = cartesianImpedanceTorque(input, config_.move);
    status_.reference = input.desired;
    status_.pose_error = output.pose_error;
    status_.motion_done = move_reference_.finished(t);
    return output.torque;
  }
  status_.pose_error = poseError(kinematics.pose, status_.reference);
  return jointImpedanceTorque(state.q, state.dq, q_hold_, config_.hold, kinematics.coriolis);
}

}  // namespace robdvt
