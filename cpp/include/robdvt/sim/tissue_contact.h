// Probe–tissue contact: the paper's spring model f = k_e (x − x_env) + c ẋ along the surface
// normal, made a tissue: stiffening with indentation, varying over the arm and viscoelastic; the
// pressure spread over the transducer face and gel-level friction.
//
// Geometry. The probe face (frame P, z into the tissue) is sampled at a grid of points. The
// normal force magnitude follows the law below at the deepest face point (its penetration δ below
// the analytic skin surface, measured along the local normal); each penetrating point carries a
// share of it proportional to its own penetration, so a tilted probe feels the restoring torque
// of an uneven pressure. Using the deepest point (rather than a per-point Winkler law) keeps the
// stated stiffness exact on the curved arm: a 37.5 mm face over a ~40 mm-radius arm touches with
// only its centre at shallow indentation, where a per-point law would give ~⅔ of the stiffness.
//
// Normal force (TissueLaw; N, m, s). With s the local stiffness scale under the deepest point
// (Phantom::stiffnessScale), K = arm.stiffness, b = tissue.growth, F_ref = 6 N:
//   relaxed elastic force   f_e(δ) = s·k0·(exp(b δ) − 1)/b          (b = 0: s·k0·δ)
//   its tangent stiffness   k(δ)   = s·k0·exp(b δ) = b·f_e + s·k0
//   k0 = K − b·F_ref, so that at s = 1 the tangent where f_e = F_ref is exactly K.
//   Viscoelasticity, quasi-linear (Fung) with one relaxation time τ: f = f_e + h + c·δ̇ with
//   dh/dt = r·df_e/dt − h/τ, r = p/(1 − p), p = tissue.relaxation.fraction. Pressed to δ and
//   held, the force jumps to f_e/(1 − p) and relaxes to f_e as f_e·(1 + r·exp(−t/τ)).
//   Per step: h ← exp(−Δt/τ)·h + r·(f_e − f_e,previous) (exact for a step in δ). The force
//   never pulls: f ≥ 0.
//   c = arm.damping, a Kelvin–Voigt dashpot in parallel (as the paper's spring model).
// The stateless compute() gives the contact of a probe held long enough at that pose for the
// tissue to have relaxed (h = 0): what the ultrasound simulator and probe placement use, so that
// its deformation and its force agree with the world's at rest. The world's step uses the
// stateful overload.
//
// Frames: the tissue is the phantom's, at its pose T_B_A (patient_motion.h). The overloads with a
// PhantomPose convert the probe pose and twist into the phantom's frame A (the twist relative to
// the moving tissue: damping and friction see the probe's motion against the skin), compute there
// and return force and torque in B; the others are the still patient (A = B).
//
// Real-time safe: fixed-size storage, no allocation, no exceptions (every compute overload,
// relax(), the law functions).
#pragma once

#include <array>

#include "robdvt/core/types.h"
#include "robdvt/sim/patient_motion.h"

namespace robdvt {

class Phantom;
struct PhantomSpec;

struct TissueLaw {
  double stiffness = 1500.0;         // K, N/m: relaxed tangent at kStiffnessReferenceForce, s = 1
  double growth = 0.0;               // b, 1/m
  double damping = 30.0;             // c, N·s/m
  double relaxation_fraction = 0.0;  // p, share of the instantaneous force that relaxes away
  double relaxation_time = 1.0;      // τ, s
};

// The spec's tissue (arm.stiffness, arm.damping, tissue:); a linear, purely elastic spring of
// arm.stiffness when plant.ideal.
TissueLaw tissueLaw(const PhantomSpec& spec);
// k0 = K − b·F_ref, N/m: the tangent stiffness at zero indentation (s = 1).
double baseStiffness(const TissueLaw& law);
// Relaxed elastic force f_e at indentation δ ≥ 0 (m), N, for s = 1.
double elasticForce(const TissueLaw& law, double indentation);
// Tangent stiffness k(δ), N/m, for s = 1.
double tangentStiffness(const TissueLaw& law, double indentation);
// Inverse of elasticForce: the indentation (m) of relaxed elastic force `force` ≥ 0 N, s = 1.
double indentationAtForce(const TissueLaw& law, double force);

struct TissueContactParams {
  TissueLaw law;
  double friction;           // gel-level Coulomb coefficient, dimensionless
  double friction_velocity;  // m/s, below which friction fades in linearly (no stiction)
  double face_length_x;      // m, along x_P (elevation width of the face)
  double face_length_y;      // m, along y_P (the array footprint L_p)
};

struct TissueContactState {
  static constexpr int kPointsX = 3;
  static constexpr int kPointsY = 13;
  static constexpr int kPoints = kPointsX * kPointsY;

  bool in_contact = false;
  double normal_force = 0.0;     // N, force the probe exerts on the tissue, ≥ 0
  double indentation = 0.0;      // m, penetration δ of the deepest face point
  double elastic_force = 0.0;    // N, relaxed elastic part s·f_e(δ)
  double relaxing_force = 0.0;   // N, viscoelastic part h (0 from the stateless compute)
  double stiffness_scale = 1.0;  // s under the deepest face point (1 out of contact)
  Eigen::Vector3d force = Eigen::Vector3d::Zero();   // total force ON THE PROBE, in B, N
  Eigen::Vector3d torque = Eigen::Vector3d::Zero();  // about the TCP, in B, N·m
  std::array<double, kPoints> point_indentation{};   // m, per face point (≤ 0: no contact)
};

// The tissue's viscoelastic memory, carried from step to step by its owner (the world).
struct TissueMemory {
  double elastic_force = 0.0;   // N, s·f_e of the previous step
  double relaxing_force = 0.0;  // N, h of the previous step
};

class TissueContact {
 public:
  TissueContact(const Phantom& phantom, const TissueContactParams& params);

  // Contact of the probe with TCP pose (position p_B, rotation R_B_P) moving with twist
  // (TCP linear velocity m/s, angular rad/s, in B), the tissue relaxed (h = 0).
  void compute(const Eigen::Vector3d& p_B, const Eigen::Matrix3d& R_B_P, const Vector6d& twist,
               TissueContactState& state) const;
  // The same over one step of dt (s) of a tissue whose memory is `memory` (updated).
  void compute(const Eigen::Vector3d& p_B, const Eigen::Matrix3d& R_B_P, const Vector6d& twist,
               double dt, TissueMemory& memory, TissueContactState& state) const;
  // The same two on the phantom at pose `phantom` (TCP pose and twist in B; force, torque in B).
  void compute(const Eigen::Vector3d& p_B, const Eigen::Matrix3d& R_B_P, const Vector6d& twist,
               const PhantomPose& phantom, TissueContactState& state) const;
  void compute(const Eigen::Vector3d& p_B, const Eigen::Matrix3d& R_B_P, const Vector6d& twist,
               double dt, TissueMemory& memory, const PhantomPose& phantom,
               TissueContactState& state) const;
  // Memory of a tissue fully relaxed at the contact `state` (e.g. after a teleport).
  static void relax(const TissueContactState& state, TissueMemory& memory);

  const TissueContactParams& params() const { return params_; }
  // Face point i in P (z = 0 plane), m.
  const Eigen::Vector3d& facePoint(int i) const { return face_points_[i]; }

 private:
  struct Geometry {
    std::array<Eigen::Vector3d, TissueContactState::kPoints> offsets;  // face point − TCP, in B
    std::array<Eigen::Vector3d, TissueContactState::kPoints> normals;  // skin normal under each
    int deepest = 0;
    double total_indentation = 0.0;
    double indentation_rate = 0.0;  // m/s of the deepest point along −normal
  };
  // Penetrations, the deepest point, its rate, the elastic force and the stiffness scale.
  void measure(const Eigen::Vector3d& p_B, const Eigen::Matrix3d& R_B_P, const Vector6d& twist,
               Geometry& geometry, TissueContactState& state) const;
  // Spreads state.normal_force over the face points with friction: state.force, state.torque.
  void distribute(const Geometry& geometry, const Vector6d& twist, TissueContactState& state) const;

  const Phantom& phantom_;
  TissueContactParams params_;
  double relaxation_ratio_;    // r = p / (1 − p)
  std::array<Eigen::Vector3d, TissueContactState::kPoints> face_points_;
};

}  // namespace robdvt
