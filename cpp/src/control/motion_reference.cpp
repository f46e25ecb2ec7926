#include "robdvt/control/motion_reference.h"

#include <algorithm>
#include <cmath>

namespace robdvt {
namespace {
constexpr double kMinJerkPeakSpeedFactor = 1.875;  // max σ'(τ) at τ = ½
constexpr double kMinJerkPeakAccelerationFactor = 5.7735;  // max σ''(τ) = 10/√3 at τ = ½ ∓ √3/6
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
  duration_ = std::max({limits.min_duration, minJerkDuration(distance, limits.max_linear_speed),
                        minJerkDuration(rotation_angle_, limits.max_angular_speed),
                        std::sqrt(kMinJerkPeakAccelerationFactor * distance /
                                  limits.max_linear_acceleration),
                        std::sqrt(kMinJerkPeakAccelerationFactor * rotation_angle_ /
                                  limits.max_angular_acceleration)});
}

double minJerkDuration(double distance, double max_speed) {
  return kMinJerkPeakSpeedFactor / kReferenceSpeedMargin * distance / max_speed;
}

double minJerkProgress(double tau) {
  tau = std::clamp(tau, 0.0, 1.0);
  const double tau2 = tau * tau;
  return tau2 * tau * (10.0 - 15.0 * tau + 6.0 * tau2);
}

double MinJerkPoseReference::progress(double t) const {
  return duration_ > 0.0 ? minJerkProgress((t - t0_) / duration_) : 1.0;
}

void MinJerkPoseReference::sample(double t, Pose& pose, Vector6d& twist) const {
  const double tau = duration_ > 0.0 ? std::clamp((t - t0_) / duration_, 0.0, 1.0) : 1.0;
  const double tau2 = tau * tau;
  const double sigma = minJerkProgress(tau);
  const double sigma_rate =
      duration_ > 0.0 ? 30.0 * tau2 * (1.0 - 2.0 * tau + tau2) / duration_ : 0.0;  // 1/s
  pose.position = start_.position + sigma * (goal_.position - start_.position);
  pose.orientation = start_.orientation.slerp(sigma, goal_.orientation);
  twist.head<3>() = sigma_rate * (goal_.position - start_.position);
  twist.tail<3>() = sigma_rate * rotation_angle_ * rotation_axis_;
}

}  // namespace robdvt

namespace robdvt {

void LinearPoseReference::start(double t0, const Pose& start, const Eigen::Vector3d& goal,
                                double speed, double acceleration) {
  t0_ = t0;
  start_ = start.position;
  goal_ = goal;
  orientation_ = start.orientation;
  distance_ = (goal - start.position).norm();
  direction_ = distance_ > 0.0 ? Eigen::Vector3d((goal - start.position) / distance_)
                               : Eigen::Vector3d::UnitZ();
  acceleration_ = acceleration;
  // Triangle profile when the distance is too short to reach the cruise speed.
  cruise_speed_ = std::min(speed, std::sqrt(acceleration * distance_));
  ramp_time_ = cruise_speed_ > 0.0 ? cruise_speed_ / acceleration : 0.0;
  duration_ = cruise_speed_ > 0.0 ? distance_ / cruise_speed_ + ramp_time_ : 0.0;
}

void LinearPoseReference::sample(double t, Pose& pose, Vector6d& twist) const {
  const double tau = std::clamp(t - t0_, 0.0, duration_);
  double travelled = 0.0;
  double speed = 0.0;
  if (tau < ramp_time_) {
    speed = acceleration_ * tau;
    travelled = 0.5 * acceleration_ * tau * tau;
  } else if (tau <= duration_ - ramp_time_) {
    speed = cruise_speed_;
    travelled = 0.5 * cruise_speed_ * ramp_time_ + cruise_speed_ * (tau - ramp_time_);
  } else {
    const double remaining = duration_ - tau;
    speed = acceleration_ * remaining;
    travelled = distance_ - 0.5 * acceleration_ * remaining * remaining;
  }
  pose.position = start_ + std::min(travelled, distance_) * direction_;
  pose.orientation = orientation_;
  twist.head<3>() = speed * direction_;
  twist.tail<3>().setZero();
}

}  // namespace robdvt
