// The 6D path virtual fixture's laws (paper Sec. IV-B, Eq. 7–8): how the clinician's hand moves
// the probe along the path and, with the foot pedal held, changes the desired contact force.
// Pure laws and one small stateful integrator; real-time safe (no allocation, no I/O).
//
// Interaction force (Eq. 7's f_i = f_est − f_m): the force the hand applies to the probe through
// the handle, above the F/T sensor. f_est is the external force on the robot at P estimated from
// the joint torques (libfranka's O_F_ext_hat_K, in B: it sees the hand and the tissue); f_m the
// force the tissue applies to the probe as the payload-compensated F/T sensor measures it (it
// does not see the hand). With f_env,P the force the probe exerts on its environment in P
// (environmentWrench), the tissue pushes the robot with −R_B_P f_env,P, so in B
//   f_i = O_F_ext_hat_K(force) + R_B_P f_env,P.
//
// Eq. 7, pedal released, along the unit path tangent t (towards s = 1) in B:
//   v = g_x · Dzone(Lim(f_i·t, −c_x, c_x), d_x)            m/s along the path,
//   |v| ≤ min(max_path_speed, the plan's speed profile),    ṡ = v / s_N,  s = Lim(∫ṡ dt, 0, 1);
// the paper's k_pi⁻¹ is g_x / s_N (s is normalised arc length, s_N the path's length in m). The
// speed the fixture moves s at follows v within max_path_acceleration (no velocity step on the
// reference when the push crosses the dead zone: with the authors' gain, 0.29 N of push beyond
// it already reaches the 20 mm/s cap).
// Eq. 8, pedal held, along the probe axis n_z (into the skin) in B:
//   ḟ_d = g_z · Dzone(Lim(f_i·n_z, −c_z, c_z), d_z)          N/s,
//   f_d = Lim(∫ḟ_d dt, f_min, f_max);
// the paper's k_fi⁻¹ is g_z. The pedal switches between them: released, f_d holds; held, s stops
// (its speed comes down within max_path_acceleration).
// Pressing the handle into the skin raises f_d, lifting it lowers f_d.
//
// A detent (setDetent: the planned site s_site, INTERACT's s_start with the command's detent
// flag): pedal released and the hand inside the path dead zone (Eq. 7 gives 0), s within
// detent_width of arc length of the site moves to it at
//   v = −Lim(x / detent_time, ±min(detent_speed, max_path_speed, the plan's speed limit)),
//   x = (s − s_site) s_N (m),
// within max_path_acceleration like every other motion of s: a hand that lets go near a site
// leaves the probe on it. A push beyond the dead zone moves s by Eq. 7 as anywhere else (the
// hand pushes through the detent); with the pedal held s stays where it is.
//
// f_i is low-passed (first order, interaction_bandwidth) before both laws: on the default plant
// the estimate's friction residual while the probe moves reaches 0.9 N along x_P and its joint
// torque noise 0.06–0.25 N (1σ) (tests/cpp/sim/test_plant_estimate.cpp); the dead zones are
// above both, and the filter removes most of the noise and of the hand's 8–12 Hz tremor.
// Units SI: N, m/s, N/s; forces and directions in B.
#pragma once

#include <Eigen/Core>

#include "robdvt/core/types.h"

namespace robdvt {

struct VirtualFixtureParams {
  double interaction_bandwidth = 5.0;  // Hz, low-pass of f_i
  double path_dead_zone = 1.0;         // N, d_x of Eq. 7
  double path_force_limit = 4.5;       // N, c_x: f_i·t is limited to ±c_x
  double path_gain = 0.07;             // m/s per N, g_x = s_N / k_pi
  double max_path_speed = 0.02;        // m/s along the path
  double max_path_acceleration = 0.1;  // m/s², of the speed s moves at
  double force_dead_zone = 1.5;        // N, d_z of Eq. 8
  double force_force_limit = 4.0;      // N, c_z: f_i·n_z is limited to ±c_z
  double force_gain = 2.0;             // N/s per N, g_z = 1 / k_fi
  double f_min = 1.0;                  // N, bounds of f_d
  double f_max = 12.0;                 // N
  double detent_width = 0.003;         // m of arc length on either side of the site it captures
  double detent_speed = 0.005;         // m/s, the most a detent moves s at
  double detent_time = 0.1;            // s, time constant of its pull near the site
};

// The paper's Dzone(f, d): 0 for |f| ≤ d, else f ∓ d (continuous, odd). d ≥ 0.
double deadZone(double f, double d);

// Eq. 7: the speed along the path (m/s, positive towards s = 1) for the hand's force along the
// path tangent `f_along` (N), capped at ±min(max_path_speed, speed_limit).
double pathSpeed(double f_along, const VirtualFixtureParams& params, double speed_limit);

// The detent's speed along the path (m/s, positive towards s = 1) at `offset` m of arc length
// from its site (s − s_site, times s_N), capped at ±min(detent_speed, max_path_speed,
// speed_limit); 0 beyond detent_width.
double detentSpeed(double offset, const VirtualFixtureParams& params, double speed_limit);

// Eq. 8: the rate of the desired force (N/s) for the hand's force along the probe axis
// `f_axial` (N, positive into the skin).
double desiredForceRate(double f_axial, const VirtualFixtureParams& params);

// f_i in B from O_F_ext_hat_K (B) and the force the probe exerts on its environment in P.
Eigen::Vector3d interactionForce(const Vector6d& O_F_ext_hat_K,
                                 const Eigen::Vector3d& environment_force_P,
                                 const Eigen::Matrix3d& R_B_P);

// Eq. 7–8 integrated tick by tick, with the low-pass of f_i and the pedal's switch.
class VirtualFixture {
 public:
  explicit VirtualFixture(const VirtualFixtureParams& params) : params_(params) {}

  // Starts at path parameter s with desired force f_d (clamped to [f_min, f_max]); the filter
  // starts at `f_i` (B).
  void reset(double s, double f_d, const Eigen::Vector3d& f_i);
  // A new desired force (clamped to [f_min, f_max]); nothing else changes.
  void setDesiredForce(double f_d);
  // The detent at path parameter s_site (the planned site), or none; reset() keeps it.
  void setDetent(bool on, double s_site);
  bool hasDetent() const { return has_detent_; }
  double detentSite() const { return detent_s_; }

  // One tick of `dt` s: f_i (B), the unit path tangent at s and the unit probe axis (B), the
  // pedal, the path length s_N (m) and the plan's speed limit at s (m/s).
  void update(const Eigen::Vector3d& f_i, const Eigen::Vector3d& tangent,
              const Eigen::Vector3d& axis, bool pedal_pressed, double path_length,
              double speed_limit, double dt);

  double s() const { return s_; }
  double sRate() const { return s_rate_; }          // 1/s
  double pathSpeed() const { return path_speed_; }  // m/s along the path (0 at a path end)
  double commandedSpeed() const { return commanded_speed_; }  // m/s, Eq. 7's or the detent's (before the slew)
  double desiredForce() const { return f_d_; }      // N
  double desiredForceRate() const { return f_d_rate_; }  // N/s (0 at a bound)
  const Eigen::Vector3d& filteredForce() const { return f_i_; }  // N, B

 private:
  VirtualFixtureParams params_;
  Eigen::Vector3d f_i_ = Eigen::Vector3d::Zero();
  double s_ = 0.0;
  double s_rate_ = 0.0;
  double path_speed_ = 0.0;
  double commanded_speed_ = 0.0;
  double f_d_ = 0.0;
  double f_d_rate_ = 0.0;
  bool has_detent_ = false;
  double detent_s_ = 0.0;
};

}  // namespace robdvt
