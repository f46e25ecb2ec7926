#include "robdvt/robot/path_reachability.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <vector>

#include "robdvt/robot/panda_limits.h"

namespace robdvt {
namespace {

// 180° about z_P, applied on the right of F_Q(s): same probe axis, x and y reversed.
const Eigen::Quaterniond kHalfTurnAboutZ(0.0, 0.0, 0.0, 1.0);

std::string format(const char* pattern, double a, double b = 0.0, double c = 0.0) {
  char text[160];
  std::snprintf(text, sizeof text, pattern, a, b, c);
  return text;
}

// What is wrong at one sample: `kind` groups samples into ranges ("joint 7", "ik", ...), the
// sample with the largest `severity` of a range describes it.
struct SampleProblem {
  std::string kind;
  std::string text;
  double severity = 0.0;
};

// An IK that did not converge, described: "no IK solution (P mm, R° short[ with joint J at its
// limit])".
std::string noSolution(const IkResult& ik, const JointRange& range) {
  const NearestJointLimit stuck = nearestJointLimit(ik.q, range);
  const std::string where =
      stuck.distance < 1e-6 ? " with joint " + std::to_string(stuck.joint + 1) + " at its limit" : "";
  return format("no IK solution (%.1f mm, %.2f° short", ik.position_error * 1e3,
                ik.orientation_error * 180.0 / M_PI) + where + ")";
}

// The limit of joint j (rad) that q[j] is nearer to.
double nearerLimit(const Vector7d& q, int j, const JointRange& range) {
  return q[j] - range.min[j] < range.max[j] - q[j] ? range.min[j] : range.max[j];
}

std::optional<SampleProblem> sampleProblem(KdlModel& model, const IkResult& ik,
                                           const JointRange& range,
                                           const ReachabilityParams& params) {
  if (!ik.converged) {
    return SampleProblem{"ik", noSolution(ik, range), ik.position_error + ik.orientation_error};
  }
  const NearestJointLimit nearest = nearestJointLimit(ik.q, range);
  if (nearest.distance < params.margin) {
    const int j = nearest.joint;
    const double limit = nearerLimit(ik.q, j, range);
    const std::string joint = "joint " + std::to_string(j + 1);
    return SampleProblem{joint, joint + format(" comes within %.3f rad of its limit %.4f rad (margin %.2f)",
                                               nearest.distance, limit, params.margin),
                         -nearest.distance};
  }
  Jacobian J;
  model.jacobian(ik.q, J);
  const double w = manipulability(J);
  if (w < params.min_manipulability) {
    return SampleProblem{"manipulability",
                         format("manipulability %.4f is below %.4f (near a singularity)", w,
                                params.min_manipulability),
                         -w};
  }
  return std::nullopt;
}

// The speed limit at each sample: the slower of its two segments, capped at the controller's
// scan speed, then lowered so that neighbouring limits are reachable at scan_acceleration
// (v_k² ≤ v_j² + 2 a Δ) in both directions.
void scanSpeedProfile(PathPlan& plan, const std::vector<double>& segment_speed,
                      const std::vector<int>& segment_joint, const ReachabilityParams& params) {
  const int n = params.samples;
  const double segment = plan.path.pathLength() / (n - 1);
  std::vector<int> joint(n, -1);
  for (int k = 0; k < n; ++k) {
    // The probe's angular speed is |ω_s| ṡ = |ω_s| v / s_N.
    const double turn_rate = plan.sample(static_cast<double>(k) / (n - 1)).angular_rate_ds.norm() /
                             plan.path.pathLength();  // rad per m
    double limit = std::min(params.max_scan_speed,
                            turn_rate > 0.0 ? params.max_scan_angular_speed / turn_rate : 1e9);
    for (const int i : {k, k + 1}) {
      if (i >= 1 && i < n && segment_speed[i] < limit) {
        limit = segment_speed[i];
        joint[k] = segment_joint[i];
      }
    }
    plan.speed_limit[k] = limit;
  }
  const double reach = 2.0 * params.scan_acceleration * segment;
  for (int k = 1; k < n; ++k) {
    plan.speed_limit[k] = std::min(plan.speed_limit[k],
                                   std::sqrt(plan.speed_limit[k - 1] * plan.speed_limit[k - 1] + reach));
  }
  for (int k = n - 2; k >= 0; --k) {
    plan.speed_limit[k] = std::min(plan.speed_limit[k],
                                   std::sqrt(plan.speed_limit[k + 1] * plan.speed_limit[k + 1] + reach));
  }
  const auto slowest = std::min_element(plan.speed_limit.begin(), plan.speed_limit.begin() + n);
  plan.min_speed_limit = *slowest;
  const int k = static_cast<int>(slowest - plan.speed_limit.begin());
  plan.speed_limiting_joint = *slowest < params.max_scan_speed ? joint[k] : -1;
  plan.speed_limiting_s = static_cast<double>(k) / (n - 1);
}

struct Candidate {
  PathPlan plan;
  std::string problem;  // empty: reachable
};

// How far a transit must turn the joints from `from` to `to`: the largest joint change in units of
// its velocity limit, s (the transit's duration is proportional to it).
double postureChange(const Vector7d& from, const Vector7d& to) {
  return (to - from).cwiseAbs().cwiseQuotient(toVector7d(kPandaDqMax)).maxCoeff();
}

// The first sample's IK from several seeds: the given one and the same with joint 7 half a turn
// away (the flange turns about the probe axis), each distinct solution once, in the order they
// are tried as the path's first posture: the converged ones that keep the margin, nearest the
// seed first (the shortest transit); then the other converged ones, farthest from the limits
// first; then the rest, closest to the target first.
std::vector<IkResult> firstPostures(KdlModel& model, const Pose& target, const Vector7d& q_seed,
                                    const JointRange& range, const ReachabilityParams& params) {
  constexpr double kSamePosture = 1e-3;  // rad: seeds that converge this close are one solution
  std::vector<IkResult> postures;
  for (const double turn : {0.0, -M_PI, M_PI}) {
    Vector7d seed = q_seed;
    seed[6] += turn;
    if (seed[6] < range.min[6] || seed[6] > range.max[6]) continue;
    const IkResult ik = solveInverseKinematics(model, target, seed, range, params.ik);
    const bool seen = std::any_of(postures.begin(), postures.end(), [&](const IkResult& other) {
      return (other.q - ik.q).cwiseAbs().maxCoeff() < kSamePosture;
    });
    if (!seen) postures.push_back(ik);
  }
  const auto margin = [&](const IkResult& r) { return nearestJointLimit(r.q, range).distance; };
  const auto rank = [&](const IkResult& r) {
    return !r.converged ? 2 : margin(r) >= params.margin ? 0 : 1;
  };
  std::stable_sort(postures.begin(), postures.end(), [&](const IkResult& a, const IkResult& b) {
    if (rank(a) != rank(b)) return rank(a) < rank(b);
    if (rank(a) == 0) return postureChange(q_seed, a.q) < postureChange(q_seed, b.q);
    if (rank(a) == 1) return margin(a) > margin(b);
    return a.position_error < b.position_error;
  });
  return postures;
}

// The path followed by IK from `first`, the first sample's posture (on the skin).
Candidate tryOrientation(KdlModel& model, const PathModel& path, bool flipped,
                         const IkResult& first, const JointRange& range,
                         const ReachabilityParams& params) {
  Candidate candidate;
  PathPlan& plan = candidate.plan;
  plan.path = path;
  plan.flipped = flipped;
  plan.samples = params.samples;
  plan.min_margin = 1e9;
  plan.min_manipulability = 1e9;
  std::vector<std::optional<SampleProblem>> problems(params.samples);
  const Vector7d dq_max = toVector7d(kPandaDqMax);
  std::vector<double> segment_speed(params.samples, params.max_scan_speed);  // [k]: k−1 → k
  std::vector<int> segment_joint(params.samples, -1);
  Vector7d q = first.q;
  Jacobian J;
  for (int k = 0; k < params.samples; ++k) {
    const double s = static_cast<double>(k) / (params.samples - 1);
    const PathSample sample = plan.sample(s);
    const Eigen::Vector3d n_z = sample.orientation * Eigen::Vector3d::UnitZ();
    for (const double depth : {0.0, params.contact_depth}) {
      const Pose target{sample.position + depth * n_z, sample.orientation};
      const IkResult ik = k == 0 && depth == 0.0
                              ? first
                              : solveInverseKinematics(model, target, q, range, params.ik);
      std::optional<SampleProblem> problem = sampleProblem(model, ik, range, params);
      if (depth == 0.0 && k > 0 && ik.converged) {
        // The segment from the previous sample: the fastest probe speed within the joint-speed
        // budget, which shrinks near a singularity.
        const double segment = path.pathLength() / (params.samples - 1);  // m
        const Vector7d seconds_per_metre = (ik.q - q).cwiseAbs().cwiseQuotient(dq_max) / segment;
        int joint = 0;
        const double worst = seconds_per_metre.maxCoeff(&joint);
        model.jacobian(ik.q, J);
        const double conditioning =
            std::min(1.0, manipulability(J) / params.full_speed_manipulability);
        segment_speed[k] = worst > 0.0 ? params.max_joint_speed_fraction * conditioning / worst
                                       : params.max_scan_speed;
        segment_joint[k] = joint;
      }
      if (depth == 0.0) {
        q = ik.q;
        plan.posture[k] = ik.q;
      }
      if (problem) {
        if (!problems[k] || problem->severity > problems[k]->severity) problems[k] = problem;
        continue;
      }
      plan.min_margin = std::min(plan.min_margin, nearestJointLimit(ik.q, range).distance);
      model.jacobian(ik.q, J);
      plan.min_manipulability = std::min(plan.min_manipulability, manipulability(J));
    }
  }
  scanSpeedProfile(plan, segment_speed, segment_joint, params);
  for (int k = 0; k < params.samples; ++k) {
    if (!problems[k] && plan.speed_limit[k] < params.min_scan_speed) {
      const int j = std::max(segment_joint[k], 0);
      problems[k] = SampleProblem{
          "speed", "joint " + std::to_string(j + 1) +
                       format(" limits the scan to %.1f mm/s (below %.1f mm/s: the arm must "
                              "reconfigure near a singularity)",
                              plan.speed_limit[k] * 1e3, params.min_scan_speed * 1e3),
          -plan.speed_limit[k]};
    }
  }
  // Runs of samples with the same kind of problem, each described by its worst sample.
  const double step = 1.0 / (params.samples - 1);
  constexpr int kRunsReported = 3;
  int runs = 0;
  for (auto first = problems.begin(); first != problems.end();) {
    if (!*first) {
      ++first;
      continue;
    }
    auto last = first;
    auto worst = first;
    while (last + 1 != problems.end() && *(last + 1) && (*(last + 1))->kind == (*first)->kind) {
      ++last;
      if ((*last)->severity > (*worst)->severity) worst = last;
    }
    if (runs++ < kRunsReported) {
      if (!candidate.problem.empty()) candidate.problem += "; ";
      candidate.problem += (*worst)->text + format(" for s in [%.3f, %.3f]",
                                                   (first - problems.begin()) * step,
                                                   (last - problems.begin()) * step);
    }
    first = last + 1;
  }
  if (runs > kRunsReported) {
    candidate.problem += format("; and %.0f more ranges", static_cast<double>(runs - kRunsReported));
  }
  return candidate;
}

// The problem of one transit sample, if any: IK not converged, or a joint within transit_margin
// of its limit and nearer to it than where the transit starts (a joint that starts inside the
// margin may stay there, not go deeper).
std::optional<std::string> transitSampleProblem(const IkResult& ik, const Vector7d& start_distance,
                                                const JointRange& range,
                                                const ReachabilityParams& params) {
  if (!ik.converged) return "has " + noSolution(ik, range);
  constexpr double kDeeper = 1e-3;  // rad
  const Vector7d distance = jointLimitDistance(ik.q, range);
  for (int j = 0; j < kDof; ++j) {
    if (distance[j] < params.transit_margin && distance[j] < start_distance[j] - kDeeper) {
      const double limit = nearerLimit(ik.q, j, range);
      return "brings joint " + std::to_string(j + 1) +
             format(" within %.3f rad of its limit %.4f rad (transit margin %.2f)", distance[j],
                    limit, params.transit_margin);
    }
  }
  return std::nullopt;
}

}  // namespace

std::optional<std::string> transitProblem(KdlModel& model, const Vector7d& q_from,
                                          const Pose& goal, const Vector7d& q_goal,
                                          const ReachabilityParams& params) {
  const JointRange range = pandaJointRange();
  Eigen::Isometry3d start;
  model.pose(q_from, start);
  const Eigen::Vector3d p0 = start.translation();
  const Eigen::Quaterniond r0(start.rotation());
  const Vector7d start_distance = jointLimitDistance(q_from, range);
  const Vector7d null_space_step = (q_goal - q_from) / params.transit_samples;
  Vector7d q = q_from;
  for (int k = 1; k <= params.transit_samples; ++k) {
    const double p = static_cast<double>(k) / params.transit_samples;
    const Pose target{p0 + p * (goal.position - p0), r0.slerp(p, goal.orientation)};
    const IkResult ik = solveInverseKinematics(model, target, q + null_space_step, range, params.ik);
    if (auto problem = transitSampleProblem(ik, start_distance, range, params)) {
      return *problem + format(" at %.0f %% of the way", 100.0 * p);
    }
    q = ik.q;
  }
  return std::nullopt;
}

PathSample PathPlan::sample(double s) const noexcept {
  PathSample sample = path.sample(s);
  if (flipped) {
    // Right-multiplying a constant rotation leaves the angular rate in B unchanged.
    sample.orientation = sample.orientation * kHalfTurnAboutZ;
    const Eigen::Quaterniond dq(sample.orientation_ds[0], sample.orientation_ds[1],
                                sample.orientation_ds[2], sample.orientation_ds[3]);
    const Eigen::Quaterniond flipped_dq = dq * kHalfTurnAboutZ;
    sample.orientation_ds = Eigen::Vector4d(flipped_dq.w(), flipped_dq.x(), flipped_dq.y(), flipped_dq.z());
  }
  return sample;
}

Eigen::Quaterniond PathPlan::orientation(double s) const noexcept {
  const Eigen::Quaterniond q = path.orientation(s);
  return flipped ? Eigen::Quaterniond(q * kHalfTurnAboutZ) : q;
}

Vector7d PathPlan::postureAt(double s) const noexcept {
  if (samples < 2) return posture[0];
  const double x = std::clamp(s, 0.0, 1.0) * (samples - 1);
  const int k = std::min(static_cast<int>(x), samples - 2);
  const double w = x - k;
  return (1.0 - w) * posture[k] + w * posture[k + 1];
}

double PathPlan::speedLimitAt(double s) const noexcept {
  if (samples < 2) return speed_limit[0];
  const double x = std::clamp(s, 0.0, 1.0) * (samples - 1);
  const int k = std::min(static_cast<int>(x), samples - 2);
  const double w = x - k;
  return (1.0 - w) * speed_limit[k] + w * speed_limit[k + 1];
}

std::variant<PathPlan, std::string> planPathReachability(KdlModel& model, const PathModel& path,
                                                         const Vector7d& q_seed,
                                                         const ReachabilityParams& params) {
  if (params.samples < 2 || params.samples > kPathPlanMaxSamples) {
    return "reachability: samples must be in [2, " + std::to_string(kPathPlanMaxSamples) + "]";
  }
  if (params.transit_samples < 1) return "reachability: transit_samples must be at least 1";
  const JointRange range = pandaJointRange();
  // Every first posture of both probe orientations, as fitted before turned (the image as
  // planned; a turned probe follows the same poses in other postures, which can end nearer a
  // singularity, e.g. the default phantom's re-centred path, where a RETRACT then did not
  // arrive), each in firstPostures' order.
  struct Start {
    bool flipped = false;
    Pose hover;  // where the transit ends, hover_height above F(0) along −z_P
    IkResult first;
  };
  std::vector<Start> starts;
  std::size_t postures_of[2] = {0, 0};
  for (const bool flipped : {false, true}) {
    PathPlan orientation;
    orientation.path = path;
    orientation.flipped = flipped;
    const PathSample at_start = orientation.sample(0.0);
    const Pose on_skin{at_start.position, at_start.orientation};
    const Pose hover{on_skin.position - params.hover_height * (on_skin.orientation * Eigen::Vector3d::UnitZ()),
                     on_skin.orientation};
    for (const IkResult& first : firstPostures(model, on_skin, q_seed, range, params)) {
      starts.push_back({flipped, hover, first});
      ++postures_of[flipped ? 1 : 0];
    }
  }
  std::string problems[2];  // as fitted, turned
  for (const Start& start : starts) {
    Candidate candidate = tryOrientation(model, path, start.flipped, start.first, range, params);
    if (candidate.problem.empty()) {
      const auto transit = transitProblem(model, q_seed, start.hover, start.first.q, params);
      if (!transit) return candidate.plan;
      candidate.problem = "the transit from the arm's configuration to s = 0 " + *transit;
    }
    std::string& text = problems[start.flipped ? 1 : 0];
    if (text.find(candidate.problem) != std::string::npos) continue;  // said for another posture
    if (postures_of[start.flipped ? 1 : 0] > 1) {
      text += (text.empty() ? "from the first posture with joint 7 at " : "; from the one with joint 7 at ") +
              format("%.2f rad: ", start.first.q[6]);
    }
    text += candidate.problem;
  }
  return "unreachable. As fitted: " + problems[0] + ". Turned 180° about the probe axis: " +
         problems[1] + ".";
}

PathPlan unplannedPath(const PathModel& path, const Vector7d& q) {
  PathPlan plan;
  plan.path = path;
  plan.samples = 1;
  plan.posture[0] = q;
  plan.speed_limit[0] = std::numeric_limits<double>::infinity();
  plan.min_speed_limit = plan.speed_limit[0];
  return plan;
}

}  // namespace robdvt
