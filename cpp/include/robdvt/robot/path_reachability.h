// Reachability of a scan path by this robot, checked once when a path model is accepted (in the
// LCM thread, never in the tick): inverse kinematics along the whole s range, on the skin and at
// contact depth, with every joint at least `margin` from its limits and the manipulability above
// a floor. The probe may follow the path as fitted or turned 180° about its own axis z_P (the
// same image plane, a mirrored image), as fitted first, from one of several IK postures of the
// first pose, the one nearest the arm's configuration first (the LAND transit to it is the
// shortest), provided the transit to it keeps every joint clear of its limits; its IK postures
// become the null-space posture along the path.
//
// The IK postures also set the path's scan speed profile (time scaling): at every sample the
// fastest probe speed at which no joint needs more than max_joint_speed_fraction of its velocity
// limit — a budget that shrinks in proportion to the manipulability below
// full_speed_manipulability, since near a singularity the Cartesian impedance tracks worse for
// the same joint motion (e.g. joints 5 and 7 counter-rotating through the wrist singularity) —
// and at which the probe turns no faster than max_scan_angular_speed over a bumpy skin,
// capped at the controller's scan speed and made reachable within scan_acceleration by a
// forward–backward pass. A SWEEP moves at min(v_s, profile(s)). A path whose profile falls below
// min_scan_speed is refused.
//
// A PathPlan is fixed-size (no heap): it travels through the loop's lock-free inbox and is
// evaluated in the tick (real-time safe accessors).
#pragma once

#include <array>
#include <optional>
#include <string>
#include <variant>

#include "robdvt/path/path_model.h"
#include "robdvt/robot/inverse_kinematics.h"

namespace robdvt {

inline constexpr int kPathPlanMaxSamples = 65;

struct ReachabilityParams {
  int samples = 41;                 // s samples over [0, 1], ≤ kPathPlanMaxSamples
  double contact_depth = 0.01;      // m along z_P below the skin, checked besides the skin
  double margin = 0.15;             // rad every joint keeps from its limits
  double min_manipulability = 0.005; // sqrt(det(J Jᵀ)) floor: the ready pose has 0.080, the
                                     // default phantom's oracle path 0.0115 at its lowest
  double max_scan_speed = 0.03;     // m/s, the controller's scan speed limit
  double min_scan_speed = 0.002;    // m/s: a path whose speed profile falls below it is refused
  double max_joint_speed_fraction = 0.25;   // of each joint's velocity limit a sweep may need ...
  double full_speed_manipulability = 0.015; // ... where the manipulability is at least this
  double max_scan_angular_speed = 0.25;  // rad/s the probe may turn following the path (the
                                         // rotational impedance lags by ~D/K·ω: 2.4° at 0.25)
  double scan_acceleration = 0.05;  // m/s² between the speed limits of neighbouring samples
  double hover_height = 0.01;       // m above F_p(0) where the LAND transit ends (approach.hover_height)
  int transit_samples = 20;         // IK samples along the transit from the arm to the path
  double transit_margin = 0.06;     // rad a transit keeps every joint from its limits (above the
                                    // safety joint_limit_margin; a joint already nearer may not go deeper)
  IkParams ik;
};

// A path model and how this robot follows it.
struct PathPlan {
  PathModel path;
  bool flipped = false;  // the probe is turned 180° about z_P relative to the fitted F_Q(s)
  int samples = 0;       // postures and speed limits at s_k = k / (samples − 1)
  std::array<Vector7d, kPathPlanMaxSamples> posture{};  // rad, IK on the skin
  std::array<double, kPathPlanMaxSamples> speed_limit{};  // m/s, the scan speed profile
  double min_margin = 0.0;          // rad, smallest joint-limit distance along the path
  double min_manipulability = 0.0;  // along the path
  double min_speed_limit = 0.0;     // m/s, the profile's minimum ...
  int speed_limiting_joint = -1;    // ... set by this joint (0-based; -1: none below the cap)
  double speed_limiting_s = 0.0;    // ... at this s

  bool empty() const { return path.empty(); }
  // F_p, F_Q with the flip applied (and their s-derivatives). Real-time safe.
  PathSample sample(double s) const noexcept;
  Eigen::Quaterniond orientation(double s) const noexcept;
  // Null-space posture at s (linear between samples). Real-time safe.
  Vector7d postureAt(double s) const noexcept;
  // Scan speed limit at s, m/s (linear between samples). Real-time safe.
  double speedLimitAt(double s) const noexcept;
};

// The PathPlan, or why the path is unreachable (naming the s range and joint for each probe
// orientation tried). `q_seed`: the robot's configuration now, where the LAND transit to s = 0
// starts. As fitted before turned; in each, the first posture is the IK solution of F(0) nearest
// q_seed in transit time among those from q_seed and from q_seed with joint 7 half a turn either
// way that keep the margin (a farther one only when the path or its transit is unreachable from
// the nearer); the plan is taken only if the transit from q_seed to it keeps the joints clear
// (transitProblem).
std::variant<PathPlan, std::string> planPathReachability(KdlModel& model, const PathModel& path,
                                                         const Vector7d& q_seed,
                                                         const ReachabilityParams& params);

// Why the free-space transit from configuration q_from to the probe pose `goal`, its null space
// pulled from q_from to q_goal (FreeSpaceMotion::startTransit), would run a joint into its
// limits, or nothing: IK at transit_samples poses along the transit's pose path (position on the
// straight line, orientation by the shortest rotation, as MinJerkPoseReference), each seeded with
// the previous sample's solution moved as the null-space target moves; every sample must converge
// and keep every joint transit_margin from its limits (or, for a joint already nearer at q_from,
// no nearer than there). Planning code (the LCM thread), never the tick.
std::optional<std::string> transitProblem(KdlModel& model, const Vector7d& q_from,
                                          const Pose& goal, const Vector7d& q_goal,
                                          const ReachabilityParams& params);

// A plan without a reachability check (tests, tools): as fitted, the posture `q` everywhere,
// no speed limit of its own.
PathPlan unplannedPath(const PathModel& path, const Vector7d& q);

}  // namespace robdvt
