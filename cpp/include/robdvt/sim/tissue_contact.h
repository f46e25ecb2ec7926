// Probe–tissue contact: the paper's spring model f = k_e (x − x_env) + c ẋ along the surface
// normal, with the pressure spread over the transducer face and gel-level friction.
//
// The probe face (frame P, z into the tissue) is sampled at a grid of points. The normal force
// magnitude follows the spring law at the deepest face point (its penetration below the analytic
// skin surface, measured along the local normal); each penetrating point carries a share of it
// proportional to its own penetration, so a tilted probe feels the restoring torque of an uneven
// pressure. Using the deepest point (rather than a per-point Winkler law) keeps the stated
// stiffness exact on the curved arm: a 37.5 mm face over a ~40 mm-radius arm touches with only its
// centre at shallow indentation, where a per-point law would give ~⅔ of the stiffness.
// Real-time safe: fixed-size storage, no allocation.
#pragma once

#include <array>

#include "robdvt/core/types.h"

namespace robdvt {

class Phantom;

struct TissueContactParams {
  double stiffness;          // k_e, N/m
  double damping;            // c, N·s/m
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
  double indentation = 0.0;      // m, penetration of the deepest face point
  Eigen::Vector3d force = Eigen::Vector3d::Zero();   // total force ON THE PROBE, in B, N
  Eigen::Vector3d torque = Eigen::Vector3d::Zero();  // about the TCP, in B, N·m
  std::array<double, kPoints> point_indentation{};   // m, per face point (≤ 0: no contact)
};

class TissueContact {
 public:
  TissueContact(const Phantom& phantom, const TissueContactParams& params);

  // Contact of the probe with TCP pose (position p_B, rotation R_B_P) moving with twist
  // (TCP linear velocity m/s, angular rad/s, in B).
  void compute(const Eigen::Vector3d& p_B, const Eigen::Matrix3d& R_B_P, const Vector6d& twist,
               TissueContactState& state) const;

  const TissueContactParams& params() const { return params_; }
  // Face point i in P (z = 0 plane), m.
  const Eigen::Vector3d& facePoint(int i) const { return face_points_[i]; }

 private:
  const Phantom& phantom_;
  TissueContactParams params_;
  std::array<Eigen::Vector3d, TissueContactState::kPoints> face_points_;
};

}  // namespace robdvt
