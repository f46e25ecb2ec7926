// Hybrid force/motion control of the probe on the path (paper Eq. 1–5), shared by the contact
// modes (LAND, SWEEP and INTERACT, the virtual fixture): the desired position is
//   x_d = F_p(s) + n_z z_f + δ_p,   ż_f = v_f = α v_f' + (1 − α) v_0,
// the desired orientation δ_q ⊗ F_Q(s) (with the plan's 180° flip), and the force law acts on
// e_f = f − f_d along the probe axis n_z. z_f is counted from the path point (not from the base
// origin) so that the probe's rotation along the path does not swing it: 0.5 m from the origin,
// 1° of n_z would move an absolute n_z·x by 9 mm. The damping acts on ẋ − ẋ_d (ẋ_d = F_p'(s)·ṡ +
// n_z v_f, the motion of x_d), not on ẋ as in Eq. 1, so that sweeping does not lag the path by
// D·v_s/K (0.7 mm at 15 mm/s); along n_z it damps the probe's motion relative to the force
// reference, so a landing does not overshoot by the spring's lag.
//
// Continuity: engage() takes the probe over where it is. z_f starts where the Cartesian spring
// presses with the current force, the offsets δ_p (across n_z) and δ_q from the path start at the
// probe's own and decay to zero at offset_speed / offset_angular_speed, α starts at the filter's
// steady state for the current force and f_d ramps to its target at max_force_rate when the probe
// is already pressing. A fresh landing from the hover pose is therefore exactly the paper's law.
// While landing (setLanding) and until the force first reaches f_d, config contact.landing_law
// decides whether the spring-lead correction (force_law.h, springLeadDepth) applies to z_f on
// top of Eq. 5, once: re-applied on every dip of f below f_d it would ratchet the reference in
// on stick-slip friction and the force would limit-cycle instead of settling.
// config contact.tracking_law decides whether ḟ_d (the ramp of f_d this tick) is fed forward
// through the estimated tissue stiffness (force_law.h, TrackingLaw::kFeedForward), and whether a
// hand force set for the tick (setHandForce, INTERACT) is held off the tissue.
// The path offset (setPathOffset: the ultrasound servo's, as the state machine's limiter lets it
// through) shifts the path point itself, F_p(s) + R_Q(s)·(0, lateral, depth) with R_Q(s) the path
// orientation (the plan's flip applied, so that y_P is the image's lateral axis), and its rate
// is fed into ẋ_d; engage() takes the probe over relative to the shifted path, so an offset that
// is already there when a mode starts is no step.
// The null space follows the plan's posture at s with the contact null-space stiffness, plus the
// joint-limit avoidance. Real-time safe.
#pragma once

#include "robdvt/loop/modes/exam_mode.h"

namespace robdvt {

class ContactController {
 public:
  explicit ContactController(const ControllerConfig& config);

  // Selects the force law (only while disengaged: a law never changes in contact).
  void setForceLaw(ForceControllerType type, double fundamental_gain);
  ForceControllerType forceLaw() const { return force_law_.type(); }

  void engage(const PathPlan& plan, double s, double f_d, const ModeInputs& in);
  void disengage() { engaged_ = false; }
  bool engaged() const { return engaged_; }

  void setTargetForce(double f_d) { f_d_target_ = f_d; }
  // The hand's push on the probe along n_z this tick (N, into the skin positive; INTERACT's f_i·n_z,
  // which the F/T sensor does not see). With contact.tracking_law feed_forward the arm presses
  // −hand n_z on top of the law, so the hand moves f_d (Eq. 8), not the tissue force; with
  // paper it is ignored, as in Eq. 1. Applies to the next torque() only.
  void setHandForce(double hand) { hand_force_ = hand; }
  // The path offset (lateral along y_P, depth along z_P of the path frame, m) and its rate (m/s)
  // from this tick on.
  void setPathOffset(const Eigen::Vector2d& offset, const Eigen::Vector2d& rate) {
    path_offset_ = offset;
    path_offset_rate_ = rate;
  }
  // The path point at `sample` shifted by the path offset (B, m).
  Eigen::Vector3d shiftedPathPoint(const PathSample& sample) const {
    return sample.position + pathOffsetIn(sample.orientation);
  }
  // LAND lands: config landing_law applies until the force first reaches f_d (or LAND settles,
  // or setLanding(false)). engage() clears it.
  void setLanding(bool landing) { landing_ = landing; }
  // f_d has reached its target (no ramp in progress).
  bool forceRampDone() const { return f_d_ == f_d_target_; }

  // One tick of the law at path parameter s moving at ds/dt = s_rate (1/s), with the contact
  // gains (config `contact`) or the mode's own `gains` (INTERACT's stiffer fixture).
  Vector7d torque(const PathPlan& plan, double s, double s_rate, const ModeInputs& in,
                  ControllerStatus& status);
  Vector7d torque(const PathPlan& plan, double s, double s_rate, const ModeInputs& in,
                  ControllerStatus& status, const CartesianImpedanceGains& gains);

  double s() const { return s_; }
  double forceError() const { return e_f_; }
  double forceVelocity() const { return v_f_; }
  double tissueStiffness() const { return stiffness_.stiffness(); }  // k̂_e, N/m
  // m descended along n_z since engaging.
  double descent() const { return z_f_ - z_f_engaged_; }
  double engagedAt() const { return t_engaged_; }

 private:
  // R·(0, lateral, depth): the path offset in B for path orientation R.
  Eigen::Vector3d pathOffsetIn(const Eigen::Quaterniond& path_orientation) const {
    return path_orientation * Eigen::Vector3d(0.0, path_offset_.x(), path_offset_.y());
  }

  const ControllerConfig& config_;
  ForceLaw force_law_;
  ContactEstablishmentFilter contact_filter_;
  TissueStiffnessEstimator stiffness_;
  bool engaged_ = false;
  bool landing_ = false;
  double s_ = 0.0;
  double z_f_ = 0.0;           // m, desired depth along n_z below the path point F_p(s)
  double z_f_engaged_ = 0.0;
  double t_engaged_ = 0.0;     // s, robot time of engage()
  double f_d_ = 0.0;           // N, ramped desired force
  double f_d_target_ = 0.0;    // N
  double e_f_ = 0.0;
  double v_f_ = 0.0;
  double hand_force_ = 0.0;    // N along n_z, this tick's (setHandForce)
  Eigen::Vector2d path_offset_ = Eigen::Vector2d::Zero();       // m: lateral, depth (path frame)
  Eigen::Vector2d path_offset_rate_ = Eigen::Vector2d::Zero();  // m/s
  Eigen::Vector3d lateral_offset_ = Eigen::Vector3d::Zero();  // δ_p at engage, B, m
  Eigen::AngleAxisd orientation_offset_{0.0, Eigen::Vector3d::UnitZ()};  // δ_q at engage, B
};

}  // namespace robdvt
