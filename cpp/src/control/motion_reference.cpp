#include "robdvt/control/motion_reference.h"

#include <algorithm>
#include <cmath>

namespace robdvt {
namespace {
constexpr double kMinJerkPeakSpeedFactor = 1.875;  // max σ'(τ) at τ = ½
}

void MinJerkPoseReference::start(double t0, const Pose& start, const Pose& goal,
                                 const MotionLimits& limits) {
  t0_ = t0;
  start_ = start;
  goal_ = goal;
  if (goal_.orientation.coeffs().dot(start_.orientation.coeffs()) < 0.0) {
    goal_.orientation.coeffs() = -goal_.orientation.coeffs();
  }
  const Eigen::AngleAxisd rotation(start_.orientation.conjugate() * goal_.orientation);
  rotation_angle_ = rotation.angle();
  rotation_axis_ = start_.orientation * rotation.axis();
  const double distance = (goal_.position - start_.position).norm();
  const double peak_factor = kMinJerkPeakSpeedFactor / kReferenceSpeedMargin;
  duration_ = std::max({limits.min_duration, peak_factor * distance / limits.max_linear_speed,
                        peak_factor * rotation_angle_ / limits.max_angular_speed});
}

void MinJerkPoseReference::sample(double t, Pose& pose, Vector6d& twist) const {
  const double tau = duration_ > 0.0 ? std::clamp((t - t0_) / duration_, 0.0, 1.0) : 1.0;
  const double tau2 = tau * tau;
  const double sigma = tau2 * tau * (10.0 - 15.0 * tau + 6.0 * tau2);
  const double sigma_rate =
      duration_ > 0.0 ? 30.0 * tau2 * (1.0 - 2.0 * tau + tau2) / duration_ : 0.0;  // 1/s
  pose.position = start_.position + sigma * (goal_.position - start_.position);
  pose.orientation = start_.orientation.slerp(sigma, goal_.orientation);
  twist.head<3>() = sigma_rate * (goal_.position - start_.position);
  twist.tail<3>() = sigma_rate * rotation_angle_ * rotation_axis_;
}

}  // namespace robdvt
