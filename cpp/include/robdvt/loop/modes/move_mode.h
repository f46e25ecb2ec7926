// MOVE: free-space motion to a probe pose (min-jerk, ≤ the move speed limit or the commanded
// max_speed). From in or near contact it first lifts off along −z_P at the scan speed limit, so
// the probe is never dragged across the skin. Done only on arrival (within the arrival
// tolerances of the target); a target not reached arrival_timeout after the reference ended is
// the not_arrived fault.
// RETRACT: straight along −z_P by retract_distance: off the skin at the scan speed limit (a lift
// from where the current force is continuous, for hover_height beyond the pressed depth; after
// the force ceiling fired, one that lets go of the force at once), then the rest as a free-space
// transit at the move speed limit; done on arrival. Real-time safe.
#pragma once

#include "robdvt/loop/modes/free_space_motion.h"

namespace robdvt {

class MoveMode : public ExamModeState {
 public:
  MoveMode(const ControllerConfig& config, FreeSpaceMotion& motion)
      : ExamModeState(config), motion_(motion) {}

  void enter(const ModeInputs& in, const Pose& target, double max_speed, ControllerStatus& status);
  ExamMode mode() const override { return ExamMode::kMove; }
  Vector7d run(const ModeInputs& in, ControllerStatus& status, ModeRequest& request) override;
  bool inContactPhase() const override { return phase_ == ModePhase::kLiftOff; }

 private:
  FreeSpaceMotion& motion_;
  ModePhase phase_ = ModePhase::kTransit;
  Pose target_;
  double max_speed_ = 0.0;
  bool done_ = false;
};

class RetractMode : public ExamModeState {
 public:
  RetractMode(const ControllerConfig& config, FreeSpaceMotion& motion)
      : ExamModeState(config), motion_(motion) {}

  void enter(const ModeInputs& in, ControllerStatus& status,
             FreeSpaceMotion::Unloading unloading = FreeSpaceMotion::Unloading::kGradual);
  ExamMode mode() const override { return ExamMode::kRetract; }
  Vector7d run(const ModeInputs& in, ControllerStatus& status, ModeRequest& request) override;

 private:
  FreeSpaceMotion& motion_;
  Pose goal_;
  bool lifting_ = false;
  bool done_ = false;
};

}  // namespace robdvt
