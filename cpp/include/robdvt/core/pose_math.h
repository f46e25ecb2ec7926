// Pose algebra used by the control laws. Quaternions are Eigen (w, x, y, z), unit norm.
// All functions are real-time safe (fixed-size Eigen, no allocation).
#pragma once

#include "robdvt/core/types.h"

namespace robdvt {

struct Pose {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();                // m, in B
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();   // B ← frame
};

// Orientation error of the paper's Eq. 1 (and franka_ros' Cartesian impedance):
// e_o = −R · vec(q̄ ⊗ q_d), q taken on q_d's hemisphere. Equals sin(θ/2)·u, where (u, θ) is the
// axis-angle in B of the rotation from q_d to q: ≈ ½·θ·u for small errors. In B, dimensionless.
Eigen::Vector3d orientationError(const Eigen::Quaterniond& current, const Eigen::Quaterniond& desired);

// Geodesic angle between two orientations, rad in [0, π].
double orientationErrorAngle(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b);

// Pose error x_e = [p − p_d; e_o] (m, rad-like), in B.
Vector6d poseError(const Pose& current, const Pose& desired);

}  // namespace robdvt
