// Checks a path model before anyone uses it: the controller on every PATH_MODEL message, the CLI on
// every model file. A rejected model comes with a reason that names the offending field.
// Not real-time: validatePathModel evaluates the model at kPathValidationSamples points (≈0.1 ms);
// run it where the model arrives (LCM thread), never in the tick.
#pragma once

#include <optional>
#include <string>

#include "robdvt/path/path_model.h"

namespace robdvt {

// Axis-aligned box in B that the whole path must stay inside, m. The default is docs/design.md's
// 400 × 500 × 300 mm workspace over the phantom table in front of the robot; the controller passes
// its configured box.
struct WorkspaceBox {
  Eigen::Vector3d min = Eigen::Vector3d(0.30, -0.25, 0.00);
  Eigen::Vector3d max = Eigen::Vector3d(0.70, 0.25, 0.30);

  bool contains(const Eigen::Vector3d& point) const {
    return (point.array() >= min.array()).all() && (point.array() <= max.array()).all();
  }
};

inline constexpr double kPathMinLength = 0.005;  // s_N bounds, m
inline constexpr double kPathMaxLength = 2.0;
inline constexpr double kPathMaxModulationA = 1000.0;
inline constexpr double kPathMaxKernelH = 100.0;
// θ/√h bounds: ≥ 0.6 leaves no gap between neighbouring kernels (support ±θ/√h·Δc ≥ ±Δc/2 with
// margin, so Σψ > 0 everywhere); ≤ 16 bounds the kernels seen by one evaluation (≤ 35).
inline constexpr double kPathMinTruncationRatio = 0.6;
inline constexpr double kPathMaxTruncationRatio = 16.0;
inline constexpr double kPathUnitQuaternionTolerance = 1e-6;
// Magnitude bounds of every stored number: far beyond any path in reach of the robot (a position
// weight is a deviation from the chord divided by M(s) ≤ 0.32, an orientation weight an angle),
// so that the evaluation stays finite and an absurd file is refused by name.
inline constexpr double kPathMaxPositionWeight = 10.0;      // m
inline constexpr double kPathMaxOrientationWeight = 100.0;  // rad
inline constexpr double kPathMaxEndPosition = 10.0;         // |x0|, |xg| per axis, m
inline constexpr double kPathMaxEndRotation = 100.0;        // |e_Q0|, |e_Qg| per axis, rad
// |dF_p/ds| / s_N is the probe speed per unit of commanded speed v (ds/dt = v/s_N): above this the
// parameterisation is not arc length and a commanded scan speed would be exceeded.
inline constexpr double kPathMaxSpeedRatio = 1.5;
// The length of the evaluated curve must match s_N within this fraction.
inline constexpr double kPathLengthTolerance = 0.2;
inline constexpr int kPathValidationSamples = 1001;

// Counts, array sizes, finite numbers within the magnitude bounds, kernel parameters, unit Q_g, s_N
// and a within bounds.
// Returns the reason for rejection, or nothing when the model is well-formed.
std::optional<std::string> checkPathModelStructure(const PathModelData& data);

// checkPathModelStructure, then the evaluated path: inside `workspace`, parameterised by arc length
// (speed ratio), and as long as s_N says. (The magnitude bounds keep F_Q a finite unit quaternion.)
std::optional<std::string> validatePathModel(const PathModelData& data, const WorkspaceBox& workspace);

}  // namespace robdvt
