// Smooth, speed-limited point-to-point reference for MOVE: a minimum-jerk time law
// σ(τ) = 10τ³ − 15τ⁴ + 6τ⁵ shared by a straight line in position and a slerp in orientation.
// The duration is the shortest for which the reference's peak speeds (1.875·distance/T) stay
// within kReferenceSpeedMargin of the limits, leaving room for the impedance's tracking overshoot
// (≈5 % measured on a 0.2 m move) so that the probe itself never exceeds them.
// Real-time safe after start().
#pragma once

#include "robdvt/core/pose_math.h"
#include "robdvt/core/types.h"

namespace robdvt {

inline constexpr double kReferenceSpeedMargin = 0.9;

struct MotionLimits {
  double max_linear_speed;   // m/s
  double max_angular_speed;  // rad/s
  double min_duration;       // s, so that tiny moves are not jerky
};

class MinJerkPoseReference {
 public:
  // Starts a move at time `t0` (s) from `start` to `goal`.
  void start(double t0, const Pose& start, const Pose& goal, const MotionLimits& limits);

  // Reference pose and twist (linear m/s, angular rad/s, in B) at time t; holds the goal after the end.
  void sample(double t, Pose& pose, Vector6d& twist) const;

  bool finished(double t) const { return t >= t0_ + duration_; }
  double duration() const { return duration_; }
  const Pose& goal() const { return goal_; }

 private:
  double t0_ = 0.0;
  double duration_ = 0.0;
  Pose start_;
  Pose goal_;
  Eigen::Vector3d rotation_axis_ = Eigen::Vector3d::UnitZ();  // of start → goal, in B
  double rotation_angle_ = 0.0;                                // rad
};

}  // namespace robdvt
