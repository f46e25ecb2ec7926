// Simulated patient motion: the pose T_B_A(t) of the arm phantom in the world, driven by a
// motion scenario (scenarios/motion/*.yaml).
//
// Frames. A is the phantom's own frame: every anatomy query of Phantom is in A (phantom.h,
// "Frames"), and A = B while the patient holds still (T_B_A = identity without a scenario).
// K is the arm's own frame, fixed in A: origin arm.origin (the proximal end of the arm axis, on
// the table top), x along the arm axis a, y = n (lateral, z × a), z up. A motion moves K:
// its translation p (m) is along K's axes at rest and its rotation vector θ (rad) turns the arm
// about K's axes through K's origin where the arm currently is (the translation applied first):
//   T_B_K(t) = T_A_K · Trans(p) · Rot(θ),   T_B_A(t) = T_B_K(t) · T_A_K⁻¹.
// Motions add up: p = Σ p_i(t), θ = Σ θ_i(t) (the sum of rotation vectors is exact for rotations
// about one axis, first order in the angles otherwise).
//
// Scenario file (times in s of robot time — the controller's clock, 0 when it starts — SI units,
// angles in degrees; every key below, unknown keys refused):
//   motion:
//     - {at: 40.0, step: {translate: [0, 0.008, 0], rotate_deg: [0, 0, 4]}, duration: 0.3}
//     - {at: 60.0, drift: {velocity: [0.0005, 0, 0], angular_deg_s: [0, 0, 0]}, duration: 20.0}
//     - {at: 0.0, periodic: {amplitude: [0, 0, 0.002], frequency: 0.25}, duration: 1.0e9}
//     - {flinch: {above_force: 9.0, translate: [0, 0, -0.005], duration: 0.2, once: true}}
// Each entry has exactly one of step, drift, periodic, flinch; τ = t − at:
//   step      p = translate·m(τ/duration), θ = rotate_deg·m(τ/duration), m the minimum-jerk
//             profile 10u³ − 15u⁴ + 6u⁵ clamped to u ∈ [0, 1] (zero velocity and acceleration at
//             both ends; peak speed 1.875·|translate|/duration). Stays moved.
//   drift     p = velocity·clamp(τ, 0, duration), θ = angular_deg_s·clamp(τ, 0, duration).
//   periodic  p = amplitude·sin(2π·frequency·τ), θ = rotate_deg·sin(2π·frequency·τ) (rotate_deg
//             optional) for 0 ≤ τ ≤ the last whole period within duration, 0 outside (it ends
//             where it began, without a jump).
//   flinch    a step of translate (and optional rotate_deg) over duration that starts when the
//             probe's normal force on the skin (MujocoWorld's tissue contact) first exceeds
//             above_force (N) at or after `at` (optional, default 0). once: true (the default)
//             fires it once; once: false re-arms it when the force has fallen below above_force
//             after the step ended, each firing adding another step.
// Ranges: at ∈ [0, 1e9] s; translate, amplitude ∈ [−0.1, 0.1] m; rotate_deg ∈ [−45, 45];
// velocity ∈ [−0.05, 0.05] m/s; angular_deg_s ∈ [−10, 10] °/s; frequency ∈ (0, 5] Hz; step and
// flinch duration ∈ [0.01, 1e9] s; drift and periodic duration ∈ (0, 1e9] s; above_force ∈
// (0, 100] N; at most kMaxMotions entries.
//
// Real time: parsing allocates and throws MotionScenarioError naming the file and the field
// (`motion[2].step.translate`). PatientMotion's pose(), noteContactForce() and reset() are
// real-time safe (no allocation, no exception, no lock; cost ~ number of entries).
#pragma once

#include <array>
#include <stdexcept>
#include <string>

#include <Eigen/Core>

#include "robdvt/core/pose_math.h"

namespace robdvt {

class Phantom;

class MotionScenarioError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class MotionKind { kStep, kDrift, kPeriodic, kFlinch };

struct MotionEntry {
  MotionKind kind = MotionKind::kStep;
  double at = 0.0;                                    // s of robot time
  double duration = 0.0;                              // s
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();  // m (drift: m/s; periodic: amplitude)
  Eigen::Vector3d rotation = Eigen::Vector3d::Zero();     // rad (drift: rad/s; periodic: amplitude)
  double frequency = 0.0;                             // Hz (periodic)
  double above_force = 0.0;                           // N (flinch)
  bool once = true;                                   // flinch
};

struct MotionScenario {
  static constexpr int kMaxMotions = 32;
  std::string source;  // the file (or name) it was read from; "" for the still patient
  std::array<MotionEntry, kMaxMotions> entries{};
  int count = 0;
  bool still() const { return count == 0; }
};

// Reads and validates a scenario (see above); MotionScenarioError naming `source` and the field.
MotionScenario parseMotionScenario(const std::string& yaml_text, const std::string& source);
MotionScenario loadMotionScenario(const std::string& path);

// The phantom's pose in the world and its velocity: T_B_A and the twist of frame A (linear
// velocity of A's origin, m/s, and angular velocity, rad/s, both in B). The default is the still
// patient (identity, at rest).
struct PhantomPose {
  Pose T_B_A;
  Vector6d twist = Vector6d::Zero();
  // Exactly the identity and zero twist: consumers then skip every frame change (bit for bit the
  // still world).
  bool atRest() const;
  // A point given in A, in B (m).
  Eigen::Vector3d toWorld(const Eigen::Vector3d& p_A) const { return T_B_A.position + T_B_A.orientation * p_A; }
};

// The minimum-jerk profile m(u) of a step, u clamped to [0, 1].
double minimumJerk(double u);

// Displacement of the arm frame K (see above): translation p (m) and rotation vector θ (rad),
// both along K's axes at rest.
struct ArmDisplacement {
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  Eigen::Vector3d rotation = Eigen::Vector3d::Zero();
};

// T_B_A from a displacement of K, with T_A_K = (origin, R_A_K). Exactly the identity for a zero
// displacement.
Pose phantomPoseFromDisplacement(const ArmDisplacement& displacement,
                                 const Eigen::Vector3d& origin, const Eigen::Matrix3d& R_A_K);

// The scenario played on one phantom: the pose at any robot time, flinches fired by the force.
class PatientMotion {
 public:
  PatientMotion() = default;  // the still patient
  // K from the phantom's arm (arm.origin, axis a, lateral n, z). Not real-time safe.
  PatientMotion(const MotionScenario& scenario, const Phantom& phantom);

  const MotionScenario& scenario() const { return scenario_; }
  bool still() const { return scenario_.still(); }

  // Displacement of K and T_B_A at robot time t (s), with the flinches fired so far.
  ArmDisplacement displacement(double t) const;
  Pose pose(double t) const;
  // The probe's normal force on the skin (N) at robot time t: fires the flinches it triggers.
  void noteContactForce(double t, double force);
  // Every flinch unfired (robot time restarts).
  void reset();
  // Times flinch entry i (in scenario order) fired, 0 if never.
  int flinchFirings(int i) const { return flinch_[i].firings; }

 private:
  struct FlinchState {
    int firings = 0;
    double started = 0.0;  // s, robot time of the latest firing
    bool armed = true;
  };

  MotionScenario scenario_;
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();        // K's origin in A, m
  Eigen::Matrix3d R_A_K_ = Eigen::Matrix3d::Identity();
  std::array<FlinchState, MotionScenario::kMaxMotions> flinch_{};
};

}  // namespace robdvt
