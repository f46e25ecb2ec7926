// INTERACT (s_start, f_d): the 6D path virtual fixture (paper Sec. IV-B) on the shared contact
// controller. The clinician holds the probe's handle; the HFMC holds the probe on the path pose
// F_p(s), F_Q(s) (stiff across the path, config virtual_fixture.stiffness) and the contact force
// f_d along n_z, and the hand's interaction force f_i = f_est − f_m (control/virtual_fixture.h)
// moves the targets every tick:
//   pedal released (phase guiding)   Eq. 7: the force along the path tangent moves s, at most
//                                    virtual_fixture.max_path_speed and the plan's speed profile,
//                                    speeding up and slowing down within max_path_acceleration;
//   pedal held (phase pressing)      Eq. 8: the force along the probe axis raises (pressing in)
//                                    or lowers (lifting) f_d within [f_min, f_max]; s stops.
// The hand's push along n_z (this tick's f_i·n_z, limited to ±force_force_limit as in Eq. 8) is
// handed to the contact controller every tick (ContactController::setHandForce: with
// contact.tracking_law feed_forward the arm holds it off the tissue). Unfiltered: held off
// through the laws' 5 Hz low-pass it lagged a hand letting go by 32 ms, and the tissue force dipped
// 0.26 N and then overshot 0.21 N (test_force_tracking_closed_loop, default plant).
// A pedal that goes silent for virtual_fixture.pedal_timeout of robot time counts as released
// (ControlLoop): f_d then holds where it is.
//
// Continuity, as SWEEP: in contact near the path the probe is taken over where it is
// (ContactApproach::takeOver), otherwise it approaches path point s_start and lands with f_d
// first. INTERACT commanded again while it holds the probe changes only f_d's target and the
// detent (the assisted exam commands it at each planned site). On entering, the stiffness moves from the contact gains to the fixture's over
// virtual_fixture.stiffness_ramp (no torque step from the stiffer spring). f_d starts at the
// command's f_d clamped to [f_min, f_max]. Done (motion_done) once the fixture holds the probe;
// it runs until another command. The safety supervision is every contact mode's (force ceiling,
// contact speed, tracking, workspace, commander heartbeat). Real-time safe.
#pragma once

#include "robdvt/control/virtual_fixture.h"
#include "robdvt/loop/modes/contact_approach.h"

namespace robdvt {

class InteractMode : public ExamModeState {
 public:
  InteractMode(const ControllerConfig& config, ContactApproach& approach,
               ContactController& contact)
      : ExamModeState(config),
        approach_(approach),
        contact_(contact),
        fixture_(config.interact.fixture) {}

  // `detent`: the fixture holds a detent at s_start. `continuing`: INTERACT was the active mode;
  // a fixture already holding the probe then carries on where it is, with the new f_d as its
  // target (ramped) and the new detent.
  void enter(const PathPlan& plan, double s_start, double f_d, bool detent, bool continuing,
             const ModeInputs& in, ControllerStatus& status);
  ExamMode mode() const override { return ExamMode::kInteract; }
  Vector7d run(const ModeInputs& in, ControllerStatus& status, ModeRequest& request) override;
  bool usesPath() const override { return true; }
  bool watchesCommander() const override { return true; }
  bool inContactPhase() const override;

  const VirtualFixture& fixture() const { return fixture_; }

 private:
  void startFixture(double s, const ModeInputs& in);
  // The contact gains blended towards the fixture's over stiffness_ramp since it started.
  CartesianImpedanceGains gains(double t) const;

  ContactApproach& approach_;
  ContactController& contact_;
  VirtualFixture fixture_;
  double f_d_start_ = 0.0;       // N
  double fixture_started_ = 0.0;  // s, robot time
};

}  // namespace robdvt
