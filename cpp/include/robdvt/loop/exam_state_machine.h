// The exam modes in one state machine, run inside the tick: it turns the accepted command, the
// path model and the robot state into a joint torque (without gravity). Real-time safe: no
// allocation, no I/O.
//
// Modes:
//   HOLD     joint impedance about the configuration at entry.
//   MOVE     Cartesian impedance along a min-jerk, speed-limited reference to a probe pose.
//   LAND     hybrid force/motion control (paper Eq. 1–5) above path point s_start: the desired
//            position is x_d = P_m F_p(s) + n_z (n_z·F_p(s) + z_f) = F_p(s) + n_z z_f with
//            ż_f = v_f = α v_f' + (1 − α) v_0, so the probe approaches at v_0 along its axis until
//            the contact filter α hands over to the force law; done once |e_f| < settle_error
//            for settle_time. z_f is counted from the path point (not from the base origin) so
//            that the probe's rotation along the path does not swing it: 0.5 m from the origin,
//            1° of n_z would move an absolute n_z·x by 9 mm.
//            The damping acts on ẋ − ẋ_d (ẋ_d = F_p'(s)·ṡ + n_z v_f, the motion of x_d), not on
//            ẋ as in Eq. 1, so that sweeping does not lag the path by D·v_s/K (0.7 mm at 15 mm/s).
//            Measured on the default phantom (land at 6 N): with the n_z term, no overshoot and
//            0.42 s settling; damping ẋ along n_z as in Eq. 1 gave 0.25 N overshoot and 0.47 s.
//   SWEEP    the same law while s moves from its current value to s_end at v_s / s_N
//            (v_s ≤ max_scan_speed); done at s_end.
//   RETRACT  MOVE of retract_distance along −z_P, keeping the orientation.
//   FAULT    safe hold about the configuration at the fault; left only by a HOLD command.
// Safety (whatever the mode): a contact force above max_contact_force retracts the probe; in
// LAND/SWEEP, leaving the workspace box faults and a silent commander retracts.
#pragma once

#include <cstdint>

#include "robdvt/control/force_law.h"
#include "robdvt/control/motion_reference.h"
#include "robdvt/core/pose_math.h"
#include "robdvt/loop/controller_config.h"
#include "robdvt/loop/exam_command.h"
#include "robdvt/path/path_model.h"
#include "robdvt/robot/kdl_model.h"
#include "robdvt/robot/robot_interface.h"

namespace robdvt {

// Kinematics of the probe frame P computed once per tick by the loop.
struct TickKinematics {
  Pose pose;                        // T_B_P
  Vector6d twist = Vector6d::Zero();  // J·dq, in B
  Jacobian jacobian = Jacobian::Zero();
  Vector7d coriolis = Vector7d::Zero();  // c(q, dq), N·m
};

// Fills `kinematics` for `state` from the robot model (real-time safe).
void computeTickKinematics(KdlModel& model, const RobotState& state, TickKinematics& kinematics);

struct ControllerStatus {
  ExamMode mode = ExamMode::kHold;
  ForceControllerType controller = ForceControllerType::kProposed;
  std::int64_t last_command_id = -1;
  bool motion_done = true;
  Pose reference;                       // current reference pose of P
  Vector6d pose_error = Vector6d::Zero();  // [p − p_ref (m); e_o], in B
  std::int32_t fault_flags = 0;
  double s = 0.0;      // path parameter
  double f_d = 0.0;    // N
  double f = 0.0;      // N, measured contact force along +z_P (payload compensated)
  double e_f = 0.0;    // N
  double alpha = 0.0;  // contact-establishment filter
  double v_f = 0.0;    // m/s along n_z
};

// What the tick hands the state machine besides the robot state.
struct TickContext {
  double t = 0.0;                      // s, robot time
  double dt = 0.001;                   // s, control period
  const PathModel* path = nullptr;     // current path model (may be empty)
  bool commander_silent = false;       // the exam workflow missed its heartbeat (wall clock)
};

class ExamStateMachine {
 public:
  explicit ExamStateMachine(const ControllerConfig& config);

  // Enters HOLD about the current configuration.
  void start(const RobotState& state, const TickKinematics& kinematics);
  // Switches to the commanded mode (already validated by the bridge). FAULT is left only by HOLD.
  void accept(const TickContext& context, const ExamCommand& command, const RobotState& state,
              const TickKinematics& kinematics);
  // Enters FAULT about the current configuration and records the fault flags.
  void fault(std::int32_t flags, const RobotState& state, const TickKinematics& kinematics);

  Vector7d torque(const TickContext& context, const RobotState& state,
                  const TickKinematics& kinematics);
  const ControllerStatus& status() const { return status_; }
  // True in the modes that may keep a path model in use (a new one waits until they end).
  bool usesPath() const;

 private:
  void holdHere(ExamMode mode, const RobotState& state, const TickKinematics& kinematics);
  void startMove(const TickContext& context, const Pose& target, double max_speed,
                 const RobotState& state, const TickKinematics& kinematics);
  void startContact(const PathModel& path, double s, const RobotState& state,
                    const TickKinematics& kinematics);
  void retract(std::int32_t flags, const TickContext& context, const RobotState& state,
               const TickKinematics& kinematics);
  double measuredContactForce(const RobotState& state, const TickKinematics& kinematics) const;
  Vector7d contactTorque(const TickContext& context, const RobotState& state,
                         const TickKinematics& kinematics);
  Vector7d moveTorque(const TickContext& context, const RobotState& state,
                      const TickKinematics& kinematics);

  ControllerConfig config_;
  ControllerStatus status_;
  Vector7d q_hold_ = Vector7d::Zero();
  Vector7d q_nullspace_ = Vector7d::Zero();
  MinJerkPoseReference move_reference_;
  // Contact modes
  ForceLaw force_law_;
  ContactEstablishmentFilter contact_filter_;
  double z_f_ = 0.0;            // m, desired depth along n_z below the path point F_p(s)
  double s_end_ = 1.0;
  double s_rate_ = 0.0;         // 1/s
  double settled_since_ = -1.0; // s, start of the current |e_f| < settle_error window
};

}  // namespace robdvt
