// TARE: zero the F/T sensor in free space, as a real exam does before each contact phase (the
// sensor's bias drifts). The robot holds still (joint impedance about the configuration at entry)
// for tare.settle_time, then the payload-compensated F/T wrench (ContactReading::compensated,
// before any offset) is averaged over tare.window; its mean becomes the offset that
// ExamStateMachine subtracts from every later reading, and the mode is done. What the offset
// absorbs: the sensor's bias at that moment and the payload model's error at that orientation
// (so a tare is best taken in the orientation of the scan, e.g. at the hover pose).
//
// Free space only. Whether the probe touches anything is judged once the hold has had
// settle_time (a moving joint's friction reads as force), by the joint-torque estimate
// (ContactReading::external_force, low-passed), which does not share the F/T's bias (a biased
// F/T may read "contact" in the air): above f_low, the tare stops with kFaultTareInContact and
// the old offset stays. (Refusing a TARE commanded in a mode near contact is
// ExamStateMachine::accept's.)
// Real-time safe.
#pragma once

#include "robdvt/loop/modes/hold_mode.h"

namespace robdvt {

class TareMode : public ExamModeState {
 public:
  // `offset`: the state machine's F/T offset (S: N ×3, N·m ×3), written when the window ends.
  TareMode(const ControllerConfig& config, Vector6d& offset)
      : ExamModeState(config), hold_(config, ExamMode::kTare), offset_(offset) {}

  void enter(const ModeInputs& in, ControllerStatus& status);
  ExamMode mode() const override { return ExamMode::kTare; }
  Vector7d run(const ModeInputs& in, ControllerStatus& status, ModeRequest& request) override;

 private:
  HoldMode hold_;
  Vector6d& offset_;
  Vector6d sum_ = Vector6d::Zero();
  int samples_ = 0;
  double entered_ = 0.0;  // s, robot time of enter()
  bool done_ = false;
};

}  // namespace robdvt
