// What one control tick computes once and hands to the exam state machine and its modes.
// Plain fixed-size data; real-time safe.
#pragma once

#include <cstdint>

#include "robdvt/control/force_law.h"
#include "robdvt/core/pose_math.h"
#include "robdvt/loop/exam_command.h"
#include "robdvt/robot/kdl_model.h"
#include "robdvt/robot/path_reachability.h"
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

// The payload-compensated, tared F/T reading: what the probe exerts on its environment.
struct ContactReading {
  Vector6d compensated = Vector6d::Zero();  // payload-compensated F/T wrench before the tare, S
  double f = 0.0;           // N along +z_P (docs/design.md's contact force), tared
  double force_norm = 0.0;  // N, |force| in any direction, tared
  bool touching = false;    // force_norm above f_low: the probe is in or near contact
  Eigen::Vector3d force_P = Eigen::Vector3d::Zero();  // N, the whole force on the environment, P
  // N, B: the joint-torque estimate O_F_ext_hat_K's force, low-passed at tare.contact_bandwidth
  // (its noise is ~0.25 N 1σ per axis at rest, with single ticks above 1 N; a contact lasts).
  Eigen::Vector3d external_force = Eigen::Vector3d::Zero();
};

// What the tick hands the state machine besides the robot state.
struct TickContext {
  double t = 0.0;                      // s, robot time
  double dt = 0.001;                   // s, control period
  const PathPlan* plan = nullptr;      // current path plan (may be empty)
  bool commander_silent = false;       // the owner missed its heartbeat (robot time)
  bool pedal_pressed = false;          // the foot pedal is held (a silent pedal is released)
};

// Sub-phase of a mode, published so that a commander sees what the robot is doing.
enum class ModePhase : std::int8_t {
  kNone,       // HOLD, FAULT
  kLiftOff,    // leaving the skin along −z_P at the scan speed limit
  kTransit,    // free-space move (MOVE, or to the hover pose of a contact mode)
  kLanding,    // soft landing (Eq. 4–5) at fixed s
  kInContact,  // force control at fixed s (LAND settled or settling)
  kSweeping,   // force control while s moves
  kRetract,    // leaving along −z_P (RETRACT)
  kGuiding,    // INTERACT, pedal released: the clinician's hand moves s (Eq. 7)
  kPressing,   // INTERACT, pedal held: the clinician's hand changes f_d (Eq. 8)
};

const char* modePhaseName(ModePhase phase);

struct ControllerStatus {
  ExamMode mode = ExamMode::kHold;
  ModePhase phase = ModePhase::kNone;
  ForceControllerType controller = ForceControllerType::kProposed;
  std::int64_t last_command_id = -1;
  bool motion_done = true;
  Pose reference;                          // current reference pose of P
  Vector6d pose_error = Vector6d::Zero();  // [p − p_ref (m); e_o], in B
  std::int32_t fault_flags = 0;
  double s = 0.0;      // path parameter
  double f_d = 0.0;    // N
  double f = 0.0;      // N, measured contact force along +z_P (payload compensated)
  double e_f = 0.0;    // N
  double alpha = 0.0;  // contact-establishment filter
  double v_f = 0.0;    // m/s along n_z
  double tissue_stiffness = 0.0;     // N/m, the contact controller's estimate k̂_e (contact modes)
  double probe_speed = 0.0;          // m/s, |linear velocity of P|
  double joint_limit_distance = 0.0; // rad, smallest distance of a joint to its limit
  bool probe_flipped = false;        // the path is followed turned 180° about z_P
  double scan_speed_limit = 0.0;     // m/s, the path plan's speed profile at s
  bool pedal_pressed = false;        // the foot pedal as the tick saw it
  Eigen::Vector3d interaction_force = Eigen::Vector3d::Zero();  // N, INTERACT's filtered f_i, P
  Vector6d ft_offset = Vector6d::Zero();  // the last TARE's offset, subtracted from the
                                          // payload-compensated F/T wrench (S: N ×3, N·m ×3)
  // The path offset the contact modes apply (m: lateral along y_P, depth along z_P of the path
  // frame; control/path_offset_limiter.h), how often it was cleared, and the wanted offsets
  // ignored as sent before the newest clear.
  Eigen::Vector2d path_offset = Eigen::Vector2d::Zero();
  std::int64_t path_offset_clears = 0;
  std::int64_t stale_path_offsets = 0;
};

}  // namespace robdvt
