// The contact modes on the path (paper Sec. III), both built on ContactApproach and the shared
// ContactController:
//   LAND   (s_start, f_d): approach path point s_start from wherever the probe is and land with
//          f_d; done once settled.
//   SWEEP  (s_start, s_end, v_s, f_d): from in contact near the path, carry on from where the
//          probe is — s moves from there to s_start and then to s_end at v_s / s_N, in contact —
//          otherwise approach and land at s_start first; done at s_end. s moves at
//          min(v_s, the plan's speed profile at s) / s_N, so the probe's own speed along the path
//          is bounded by v_s ≤ max_scan_speed (the continuity offsets decay at offset_speed) and
//          slows where the arm passes near a singularity; it starts and stops at
//          scan_acceleration (no velocity step on the reference).
// Real-time safe.
#pragma once

#include "robdvt/loop/modes/contact_approach.h"

namespace robdvt {

class LandMode : public ExamModeState {
 public:
  LandMode(const ControllerConfig& config, ContactApproach& approach)
      : ExamModeState(config), approach_(approach) {}

  void enter(const PathPlan& plan, double s_start, double f_d, const ModeInputs& in,
             ControllerStatus& status);
  ExamMode mode() const override { return ExamMode::kLand; }
  Vector7d run(const ModeInputs& in, ControllerStatus& status, ModeRequest& request) override;
  bool usesPath() const override { return true; }
  bool watchesCommander() const override { return true; }
  bool inContactPhase() const override;

 private:
  ContactApproach& approach_;
};

class SweepMode : public ExamModeState {
 public:
  SweepMode(const ControllerConfig& config, ContactApproach& approach, ContactController& contact)
      : ExamModeState(config), approach_(approach), contact_(contact) {}

  void enter(const PathPlan& plan, double s_start, double s_end, double v_s, double f_d,
             const ModeInputs& in, ControllerStatus& status);
  ExamMode mode() const override { return ExamMode::kSweep; }
  Vector7d run(const ModeInputs& in, ControllerStatus& status, ModeRequest& request) override;
  bool usesPath() const override { return true; }
  bool watchesCommander() const override { return true; }
  bool inContactPhase() const override;

 private:
  ContactApproach& approach_;
  ContactController& contact_;
  double s_ = 0.0;
  double s_start_ = 0.0;
  double s_end_ = 1.0;
  bool reached_start_ = false;
  double speed_ = 0.0;        // m/s along the path, commanded
  double probe_speed_ = 0.0;  // m/s along the path now (ramped at scan_acceleration)
  bool done_ = false;
};

}  // namespace robdvt
