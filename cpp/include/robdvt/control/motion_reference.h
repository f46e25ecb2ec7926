// Speed-limited references for free-space motion. Real-time safe after start().
//
// MinJerkPoseReference — point-to-point (MOVE, the transit of an approach): a minimum-jerk time law
// σ(τ) = 10τ³ − 15τ⁴ + 6τ⁵ shared by a straight line in position and a slerp in orientation.
// The duration is the shortest for which the reference's peak speeds (1.875·distance/T) stay
// within kReferenceSpeedMargin of the limits and its peak accelerations (5.77·distance/T²) within
// the acceleration limits, leaving room for the impedance's tracking overshoot (≈5 % measured on
// a 0.2 m move; 30 % on a 40 mm move before the acceleration limit) so that the probe itself
// never exceeds them.
//
// LinearPoseReference — a straight line at constant orientation with a trapezoidal speed profile
// (lift-off from the skin and RETRACT): it reaches its cruise speed within a few millimetres, so
// that a pressed probe is unloaded at once and at a known rate.
#pragma once

#include "robdvt/core/pose_math.h"
#include "robdvt/core/types.h"

namespace robdvt {

inline constexpr double kReferenceSpeedMargin = 0.9;

// σ(τ) = 10τ³ − 15τ⁴ + 6τ⁵ for τ clamped to [0, 1]: the minimum-jerk progress.
double minJerkProgress(double tau);
// The shortest minimum-jerk duration (s) over `distance` whose peak speed stays within
// kReferenceSpeedMargin of `max_speed` (same units per second).
double minJerkDuration(double distance, double max_speed);

struct MotionLimits {
  double max_linear_speed;   // m/s
  double max_angular_speed;  // rad/s
  double min_duration;       // s, so that tiny moves are not jerky
  double max_linear_acceleration = 0.1;   // m/s²: short moves, where the impedance lags and
  double max_angular_acceleration = 0.5;  // rad/s² then overshoots the speed limit, take longer
  // Of each joint's velocity limit, the most a transit's change of posture (its null-space
  // reference, interpolated with the same time law) may ask.
  double max_posture_joint_speed = 0.25;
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
  // σ at time t: 0 at the start, 1 from the end on.
  double progress(double t) const;

 private:
  double t0_ = 0.0;
  double duration_ = 0.0;
  Pose start_;
  Pose goal_;
  Eigen::Vector3d rotation_axis_ = Eigen::Vector3d::UnitZ();  // of start → goal, in B
  double rotation_angle_ = 0.0;                                // rad
};

class LinearPoseReference {
 public:
  // From `start` to `goal` (orientation: start's) at ≤ speed (m/s) with ≤ acceleration (m/s²).
  void start(double t0, const Pose& start, const Eigen::Vector3d& goal, double speed,
             double acceleration);
  void sample(double t, Pose& pose, Vector6d& twist) const;
  bool finished(double t) const { return t >= t0_ + duration_; }
  double duration() const { return duration_; }
  Pose goal() const { return {goal_, orientation_}; }

 private:
  double t0_ = 0.0;
  double duration_ = 0.0;
  double ramp_time_ = 0.0;   // s of acceleration (and of deceleration)
  double cruise_speed_ = 0.0;  // m/s
  double acceleration_ = 0.0;  // m/s²
  double distance_ = 0.0;      // m
  Eigen::Vector3d start_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d goal_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d direction_ = Eigen::Vector3d::UnitZ();
  Eigen::Quaterniond orientation_ = Eigen::Quaterniond::Identity();
};

}  // namespace robdvt
