// Fixed-size Eigen types shared by the whole core (no heap allocation in the tick).
// Units are SI; frames follow docs/design.md (B base, F flange, S F/T sensor, P probe).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace robdvt {

constexpr int kDof = 7;  // Franka Panda joints

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Vector7d = Eigen::Matrix<double, kDof, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Matrix7d = Eigen::Matrix<double, kDof, kDof>;
using Jacobian = Eigen::Matrix<double, 6, kDof>;  // rows: linear (m/s), angular (rad/s); cols: joints

}  // namespace robdvt
