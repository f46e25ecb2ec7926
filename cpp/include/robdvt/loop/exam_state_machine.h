// The exam modes in one state machine, run inside the tick: it turns the accepted command, the
// path plan and the robot state into a joint torque (without gravity). Real-time safe: no
// allocation, no I/O. One class per mode (loop/modes/), each with its own state; this class
// keeps the dispatch and the safety supervision.
//
//   HOLD     joint impedance about the configuration at entry.
//   MOVE     free-space min-jerk motion to a probe pose; lifts off first if in contact; done on
//            arrival.
//   LAND     approach path point s_start from wherever the probe is (lift-off, transit, or
//            engaged where it is) and land with f_d (Eq. 4–5); done once settled.
//   SWEEP    force control along the path from where the probe is to s_start and on to s_end
//            at v_s (or land at s_start first); done at s_end.
//   INTERACT the 6D path virtual fixture (Eq. 7–8): the clinician's hand moves s, and with the
//            pedal held changes f_d, under force control (taken over in contact near the path,
//            or after landing at s_start); done once the fixture holds the probe.
//   RETRACT  straight along −z_P by retract_distance; done on arrival.
//   FAULT    safe hold about the configuration at the fault; left only by a HOLD command.
//
// A fault reaction (RETRACT or FAULT for a violated limit, a silent commander or a mode's stop)
// stands until a HOLD acknowledges it: until then only HOLD, or a RETRACT (which keeps the
// flags), is taken. A commander that fell silent and sends on from stale state cannot put the
// probe back on the skin without first seeing, and acknowledging, what happened.
//   TARE     hold still in free space and zero the F/T (TareMode); done once averaged. Refused
//            (kFaultTareInContact, the mode unchanged) in or near contact: a contact phase, a
//            mode on the path, a RETRACT still leaving; a probe pressed on anything is found by
//            TareMode once it has held the arm still (kFaultTareInContact, then RETRACT where
//            the F/T reads contact, else FAULT).
//
// The path offset (PATH_OFFSET: the commander's ultrasound servo) passes through the limiter of
// control/path_offset_limiter.h (config path_offset: rate and total) every tick and shifts the
// contact controller's path (LAND, SWEEP, INTERACT); a RETRACT (commanded or a fault's) and a
// new path model (ControlLoop) clear it. Every other limit applies after it, unchanged.
//
// Every F/T reading is payload compensated (config payload) and tared: the last TARE's mean is
// subtracted (none before the first TARE).
//
// Safety (SafetySupervisor, checked after the mode has run, acted on in the same tick): a
// violated limit in or near contact (a contact phase, a mode on the path, or the probe touching)
// retracts the probe; in free space it faults (safe hold). Leaving the workspace box faults; a
// force above the ceiling while already retracting keeps retracting; a retract that cannot
// arrive (or moves too fast, or a joint too fast) faults. Every reaction sets its fault flag.
#pragma once

#include <cstdint>

#include "robdvt/loop/controller_config.h"
#include "robdvt/loop/exam_command.h"
#include "robdvt/loop/faults.h"
#include "robdvt/loop/modes/contact_modes.h"
#include "robdvt/loop/modes/hold_mode.h"
#include "robdvt/loop/modes/interact_mode.h"
#include "robdvt/loop/modes/move_mode.h"
#include "robdvt/loop/modes/tare_mode.h"
#include "robdvt/loop/safety_supervisor.h"
#include "robdvt/loop/tick_types.h"

namespace robdvt {

class ExamStateMachine {
 public:
  explicit ExamStateMachine(const ControllerConfig& config);
  ExamStateMachine(const ExamStateMachine&) = delete;
  ExamStateMachine& operator=(const ExamStateMachine&) = delete;

  // Enters HOLD about the current configuration.
  void start(const TickContext& context, const RobotState& state, const TickKinematics& kinematics);
  // Switches to the commanded mode (already validated by the bridge). FAULT is left only by HOLD,
  // an unacknowledged fault reaction only by HOLD or RETRACT (above); LAND/SWEEP/INTERACT
  // without a path plan are refused (kFaultNoPath).
  void accept(const TickContext& context, const ExamCommand& command, const RobotState& state,
              const TickKinematics& kinematics);
  // Enters FAULT about the current configuration and records the fault flags.
  void fault(std::int32_t flags, const TickContext& context, const RobotState& state,
             const TickKinematics& kinematics);

  Vector7d torque(const TickContext& context, const RobotState& state,
                  const TickKinematics& kinematics);
  // The commander's path offset (ignored, and counted in status().stale_path_offsets, when it
  // was sent before the newest clear).
  void wantPathOffset(const PathOffsetRequest& request);
  // Sets the path offset to zero (a new path model is in use).
  void clearPathOffset();
  const ControllerStatus& status() const { return status_; }
  // True in the modes that keep a path plan in use (a new one waits until they end).
  bool usesPath() const { return active_->usesPath(); }

 private:
  ContactReading readContact(const RobotState& state, const TickKinematics& kinematics) const;
  // One tick of ContactReading::external_force's low-pass.
  void filterExternalForce(const TickContext& context, const RobotState& state);
  // The probe is in or near contact for a TARE (see above).
  bool refusesTare(const ModeInputs& in) const;
  void observe(const ModeInputs& in);
  void enterHold(HoldMode& mode, const ModeInputs& in);
  // `flags`: the faults that stop the probe (a force above the ceiling lets go of it at once).
  void enterRetract(const ModeInputs& in, std::int32_t flags = kFaultNone);
  // Reacts to violated limits or a mode's stop request; returns true if the mode changed.
  bool react(std::int32_t flags, const ModeInputs& in);

  ControllerConfig config_;
  ControllerStatus status_;
  Vector6d ft_offset_ = Vector6d::Zero();  // the tare offset, S
  Eigen::Vector3d external_force_ = Eigen::Vector3d::Zero();  // ContactReading::external_force
  SafetySupervisor supervisor_;
  FreeSpaceMotion motion_;
  ContactController contact_;
  ContactApproach approach_;
  HoldMode hold_;
  HoldMode fault_;
  MoveMode move_;
  RetractMode retract_;
  LandMode land_;
  SweepMode sweep_;
  InteractMode interact_;
  TareMode tare_;
  PathOffsetLimiter path_offset_;
  ExamModeState* active_ = &hold_;
  bool fault_unacknowledged_ = false;  // a fault reaction that no HOLD has acknowledged yet
};

}  // namespace robdvt
