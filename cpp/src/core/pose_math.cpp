#include "robdvt/core/pose_math.h"

#include <algorithm>
#include <cmath>

namespace robdvt {

Eigen::Vector3d orientationError(const Eigen::Quaterniond& current, const Eigen::Quaterniond& desired) {
  Eigen::Quaterniond q = current;
  if (desired.coeffs().dot(q.coeffs()) < 0.0) q.coeffs() = -q.coeffs();
  const Eigen::Quaterniond difference = q.conjugate() * desired;
  return -(q.toRotationMatrix() * difference.vec());
}

double orientationErrorAngle(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  const double cos_half = std::min(1.0, std::abs(a.coeffs().dot(b.coeffs())));
  return 2.0 * std::acos(cos_half);
}

Vector6d poseError(const Pose& current, const Pose& desired) {
  Vector6d error;
  error.head<3>() = current.position - desired.position;
  error.tail<3>() = orientationError(current.orientation, desired.orientation);
  return error;
}

}  // namespace robdvt
