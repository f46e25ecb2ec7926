#include "robdvt/path/path_model_validation.h"

#include <cmath>
#include <cstdio>
#include <limits>

namespace robdvt {
namespace {

std::string format(const char* fmt, double a, double b = 0.0, double c = 0.0, double d = 0.0) {
  char buffer[256];
  std::snprintf(buffer, sizeof(buffer), fmt, a, b, c, d);
  return buffer;
}

std::optional<std::string> checkFinite(const char* field, const Eigen::Ref<const Eigen::VectorXd>& values,
                                       double bound = std::numeric_limits<double>::infinity()) {
  for (Eigen::Index i = 0; i < values.size(); ++i) {
    if (!std::isfinite(values[i])) {
      return std::string("field '") + field + "': element " + std::to_string(i) + " is not a finite number";
    }
    if (std::abs(values[i]) > bound) {
      return std::string("field '") + field + "': element " + std::to_string(i) + " is " +
             format("%g, beyond ±%g", values[i], bound);
    }
  }
  return std::nullopt;
}

std::optional<std::string> checkGroup(const char* layout_field, const char* weights_field,
                                      const PathKernelLayout& layout, const std::vector<double>& weights,
                                      double bound) {
  const std::string layout_name = std::string("field '") + layout_field;
  if (layout.count < 2 || layout.count > kPathMaxKernels) {
    return layout_name + ".count': " + std::to_string(layout.count) + " is outside [2, " +
           std::to_string(kPathMaxKernels) + "]";
  }
  if (!(layout.h > 0.0 && layout.h <= kPathMaxKernelH)) {
    return layout_name + ".h': " + format("%g is outside (0, %g]", layout.h, kPathMaxKernelH);
  }
  if (!std::isfinite(layout.theta)) return layout_name + ".theta': not a finite number";
  const double ratio = layout.theta / std::sqrt(layout.h);
  if (!(ratio >= kPathMinTruncationRatio && ratio <= kPathMaxTruncationRatio)) {
    return layout_name + ".theta': " +
           format("theta/sqrt(h) = %g is outside [%g, %g] (gaps between kernels or too many per s)", ratio,
                  kPathMinTruncationRatio, kPathMaxTruncationRatio);
  }
  if (weights.size() != 3 * static_cast<std::size_t>(layout.count)) {
    return std::string("field '") + weights_field + "': expected 3×" + std::to_string(layout.count) +
           " numbers, got " + std::to_string(weights.size());
  }
  for (std::size_t k = 0; k < weights.size(); ++k) {
    const std::string element = std::string("field '") + weights_field + "': element [" +
                                std::to_string(k / layout.count) + "][" + std::to_string(k % layout.count) + "]";
    if (!std::isfinite(weights[k])) return element + " is not a finite number";
    if (std::abs(weights[k]) > bound) return element + " is " + format("%g, beyond ±%g", weights[k], bound);
  }
  return std::nullopt;
}

}  // namespace

std::optional<std::string> checkPathModelStructure(const PathModelData& data) {
  if (data.source.size() > static_cast<std::size_t>(kPathMaxSourceLength)) {
    return "field 'source': longer than " + std::to_string(kPathMaxSourceLength) + " characters";
  }
  if (!(data.path_length >= kPathMinLength && data.path_length <= kPathMaxLength)) {
    return "field 'path_length': " +
           format("%g m is outside [%g, %g] m", data.path_length, kPathMinLength, kPathMaxLength);
  }
  if (!(data.modulation_a > 0.0 && data.modulation_a <= kPathMaxModulationA)) {
    return "field 'modulation_a': " + format("%g is outside (0, %g]", data.modulation_a, kPathMaxModulationA);
  }
  if (auto problem = checkGroup("position_kernels", "weights_position", data.position_kernels,
                                data.weights_position, kPathMaxPositionWeight)) {
    return problem;
  }
  if (auto problem = checkGroup("orientation_kernels", "weights_orientation", data.orientation_kernels,
                                data.weights_orientation, kPathMaxOrientationWeight)) {
    return problem;
  }
  if (auto problem = checkFinite("x0", data.x0, kPathMaxEndPosition)) return problem;
  if (auto problem = checkFinite("xg", data.xg, kPathMaxEndPosition)) return problem;
  if (auto problem = checkFinite("eq0", data.eq0, kPathMaxEndRotation)) return problem;
  if (auto problem = checkFinite("eqg", data.eqg, kPathMaxEndRotation)) return problem;
  if (auto problem = checkFinite("qg", data.qg)) return problem;
  const double norm = data.qg.norm();
  if (std::abs(norm - 1.0) > kPathUnitQuaternionTolerance) {
    return "field 'qg': " + format("not a unit quaternion (norm %.9g)", norm);
  }
  return std::nullopt;
}

std::optional<std::string> validatePathModel(const PathModelData& data, const WorkspaceBox& workspace) {
  if (auto problem = checkPathModelStructure(data)) return problem;
  const PathModel model(data);
  // Leaving the workspace is reported first; then the parameterisation, then the length.
  double length = 0.0;
  double worst_ratio = 0.0;
  double worst_ratio_s = 0.0;
  Eigen::Vector3d previous = Eigen::Vector3d::Zero();
  for (int k = 0; k < kPathValidationSamples; ++k) {
    const double s = static_cast<double>(k) / (kPathValidationSamples - 1);
    Eigen::Vector3d p, dp;
    model.positionAndDerivative(s, p, dp);
    if (!p.allFinite() || !dp.allFinite()) return "path: not finite at " + format("s = %.4f", s);
    if (!workspace.contains(p)) {
      return "path: leaves the workspace box at " + format("s = %.4f: (%.4f, ", s, p.x()) +
             format("%.4f, %.4f) m is outside ", p.y(), p.z()) +
             format("[%.3f, %.3f] × ", workspace.min.x(), workspace.max.x()) +
             format("[%.3f, %.3f] × ", workspace.min.y(), workspace.max.y()) +
             format("[%.3f, %.3f] m", workspace.min.z(), workspace.max.z());
    }
    const double ratio = dp.norm() / data.path_length;
    if (ratio > worst_ratio) {
      worst_ratio = ratio;
      worst_ratio_s = s;
    }
    if (k > 0) length += (p - previous).norm();
    previous = p;
  }
  if (worst_ratio > kPathMaxSpeedRatio) {
    return "path: not parameterised by arc length: " +
           format("|dF_p/ds| = %.3g × path_length at s = %.4f (limit %g)", worst_ratio, worst_ratio_s,
                  kPathMaxSpeedRatio);
  }
  if (std::abs(length - data.path_length) > kPathLengthTolerance * data.path_length) {
    return "field 'path_length': " +
           format("%.4f m, but the path is %.4f m long (tolerance %g%%)", data.path_length, length,
                  100.0 * kPathLengthTolerance);
  }
  return std::nullopt;
}

}  // namespace robdvt
