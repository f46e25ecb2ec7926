// The exam modes in one state machine, run inside the tick: it turns the accepted command and
// the robot state into a joint torque (without gravity). Real-time safe: no allocation, no I/O.
// Modes so far: HOLD (joint impedance about the configuration at entry), MOVE (Cartesian
// impedance along a min-jerk, speed-limited reference to the commanded probe pose, then holding
// it), FAULT (safe hold about the configuration at the fault; left only by a HOLD command).
#pragma once

#include <cstdint>

#include "robdvt/control/motion_reference.h"
#include "robdvt/core/pose_math.h"
#include "robdvt/loop/controller_config.h"
#include "robdvt/loop/exam_command.h"
#include "robdvt/robot/robot_interface.h"

namespace robdvt {

// Kinematics of the probe frame P computed once per tick by the loop.
struct TickKinematics {
  Pose pose;                        // T_B_P
  Vector6d twist = Vector6d::Zero();  // J·dq, in B
  Jacobian jacobian = Jacobian::Zero();
  Vector7d coriolis = Vector7d::Zero();  // c(q, dq), N·m
};

struct ControllerStatus {
  ExamMode mode = ExamMode::kHold;
  std::int64_t last_command_id = -1;
  bool motion_done = true;
  Pose reference;                       // current reference pose of P (MOVE), else the held pose
  Vector6d pose_error = Vector6d::Zero();  // [p − p_ref (m); e_o], in B
  std::int32_t fault_flags = 0;
};

class ExamStateMachine {
 public:
  explicit ExamStateMachine(const ControllerConfig& config);

  // Enters HOLD about the current configuration.
  void start(const RobotState& state, const TickKinematics& kinematics);
  // Switches to the commanded mode (already validated). FAULT is left only by HOLD.
  void accept(double t, const ExamCommand& command, const RobotState& state,
              const TickKinematics& kinematics);
  // Enters FAULT about the current configuration and records the fault flags.
  void fault(std::int32_t flags, const RobotState& state, const TickKinematics& kinematics);

  Vector7d torque(double t, const RobotState& state, const TickKinematics& kinematics);
  const ControllerStatus& status() const { return status_; }

 private:
  void holdHere(ExamMode mode, const RobotState& state, const TickKinematics& kinematics);

  ControllerConfig config_;
  ControllerStatus status_;
  Vector7d q_hold_ = Vector7d::Zero();
  Vector7d q_nullspace_ = Vector7d::Zero();
  MinJerkPoseReference move_reference_;
};

}  // namespace robdvt
