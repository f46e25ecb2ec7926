// Inverse kinematics and the reachability check of scan paths (robot/inverse_kinematics.h,
// robot/path_reachability.h) on the Panda model.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <variant>

#include "robdvt/loop/controller_config.h"
#include "robdvt/path/path_model_json.h"
#include "robdvt/robot/panda_limits.h"
#include "robdvt/robot/path_reachability.h"

namespace robdvt {
namespace {

const std::string kUrdf = "models/panda/panda.urdf";

TEST(InverseKinematics, ReachesPosesOfRandomConfigurationsFromTheReadyPose) {
  KdlModel model(kUrdf);
  const JointRange range = pandaJointRange();
  std::mt19937 rng(3);
  int converged = 0;
  for (int trial = 0; trial < 50; ++trial) {
    Vector7d q;
    for (int j = 0; j < kDof; ++j) {
      // Inside the inner 60 % of each range, a pose the ready pose can reach continuously.
      const double centre = 0.5 * (range.min[j] + range.max[j]);
      const double half = 0.3 * (range.max[j] - range.min[j]);
      q[j] = std::uniform_real_distribution<double>(centre - half, centre + half)(rng);
    }
    Eigen::Isometry3d T;
    model.pose(q, T);
    const Pose target{T.translation(), Eigen::Quaterniond(T.rotation())};
    const IkResult ik = solveInverseKinematics(model, target, toVector7d(kPandaReadyPose), range, IkParams{});
    if (!ik.converged) continue;
    ++converged;
    model.pose(ik.q, T);
    EXPECT_LT((T.translation() - target.position).norm(), 1e-5);
    EXPECT_LT(orientationErrorAngle(Eigen::Quaterniond(T.rotation()), target.orientation), 1e-4);
    EXPECT_TRUE((ik.q.array() >= range.min.array()).all() && (ik.q.array() <= range.max.array()).all());
  }
  // Some random poses need a different elbow branch than the ready pose leads to.
  EXPECT_GE(converged, 40);
}

TEST(PathReachability, TheDefaultOraclePathIsReachableAsFittedWithMargin) {
  KdlModel model(kUrdf);
  const PathModel path(loadPathModelJson("tests/data/oracle_path_default.json"));
  const ReachabilityParams params = defaultControllerConfig().reachability;
  auto result = planPathReachability(model, path, toVector7d(kPandaReadyPose), params);
  ASSERT_TRUE(std::holds_alternative<PathPlan>(result)) << std::get<std::string>(result);
  const PathPlan& plan = std::get<PathPlan>(result);
  std::printf("default path: flipped %d, min joint margin %.3f rad, min manipulability %.4f\n",
              plan.flipped, plan.min_margin, plan.min_manipulability);
  EXPECT_FALSE(plan.flipped);
  EXPECT_GE(plan.min_margin, params.margin);
  EXPECT_EQ(plan.samples, params.samples);
  // Each posture puts the probe on the path.
  for (int k = 0; k < plan.samples; ++k) {
    const double s = static_cast<double>(k) / (plan.samples - 1);
    Eigen::Isometry3d T;
    model.pose(plan.postureAt(s), T);
    EXPECT_LT((T.translation() - path.position(s)).norm(), 1e-4) << s;
  }
}

// The default path's first pose has two IK solutions within the margin from the ready pose and
// from it with joint 7 half a turn back (A: joint 1 −0.03, joint 3 −0.24 rad; B: −0.19, −0.07).
// From an arm configured near either, that one is the first posture (the shortest transit).
TEST(PathReachability, TheFirstPostureIsTheSolutionNearestTheArm) {
  KdlModel model(kUrdf);
  const PathModel path(loadPathModelJson("tests/data/oracle_path_default.json"));
  const ReachabilityParams params = defaultControllerConfig().reachability;
  const JointRange range = pandaJointRange();
  const Pose first{path.position(0.0), path.orientation(0.0)};
  Vector7d seed_b = toVector7d(kPandaReadyPose);
  seed_b[6] -= M_PI;
  const IkResult a = solveInverseKinematics(model, first, toVector7d(kPandaReadyPose), range, IkParams{});
  const IkResult b = solveInverseKinematics(model, first, seed_b, range, IkParams{});
  ASSERT_TRUE(a.converged && b.converged);
  ASSERT_GT((a.q - b.q).cwiseAbs().maxCoeff(), 0.15);
  const Vector7d nudge = (Vector7d() << 0.02, -0.02, 0.02, 0.02, -0.02, 0.02, -0.02).finished();
  for (const Vector7d& solution : {a.q, b.q}) {
    ASSERT_GE(nearestJointLimit(solution, range).distance, params.margin);
    auto result = planPathReachability(model, path, solution + nudge, params);
    ASSERT_TRUE(std::holds_alternative<PathPlan>(result)) << std::get<std::string>(result);
    const PathPlan& plan = std::get<PathPlan>(result);
    EXPECT_FALSE(plan.flipped);
    EXPECT_LT((plan.posture[0] - solution).cwiseAbs().maxCoeff(), 0.05)
        << plan.posture[0].transpose() << " vs " << solution.transpose();
  }
}

// The transit turns the flange by the shortest rotation: from joint 7 at −2.5 rad to the pose of
// joint 7 at +2.5 rad that is 1.28 rad further down, through joint 7's limit −2.90 rad (the long
// way up is 5.0 rad); to the pose of −1.5 rad it is 1.0 rad up and clear.
TEST(PathReachability, ATransitTurningJoint7PastItsLimitIsNamed) {
  KdlModel model(kUrdf);
  const ReachabilityParams params = defaultControllerConfig().reachability;
  Vector7d from = toVector7d(kPandaReadyPose);
  from[6] = -2.5;
  const auto transit_to = [&](double joint_7) {
    Vector7d to = toVector7d(kPandaReadyPose);
    to[6] = joint_7;
    Eigen::Isometry3d T;
    model.pose(to, T);
    return transitProblem(model, from, Pose{T.translation(), Eigen::Quaterniond(T.rotation())}, to, params);
  };
  const auto through_the_limit = transit_to(2.5);
  ASSERT_TRUE(through_the_limit.has_value());
  EXPECT_NE(through_the_limit->find("joint 7 within"), std::string::npos) << *through_the_limit;
  EXPECT_NE(through_the_limit->find("-2.8973"), std::string::npos) << *through_the_limit;
  const auto clear = transit_to(-1.5);
  EXPECT_FALSE(clear.has_value()) << *clear;
}

// With the arm turned 2.5 rad about its base, the default path as fitted is reachable from its
// first posture there, but the straight transit to it runs joint 2 into its limit (and turned, the
// path runs joint 7 into its): the path is refused before any motion, naming the transit.
TEST(PathReachability, APathWhoseTransitRunsAJointIntoItsLimitIsRefusedNamingIt) {
  KdlModel model(kUrdf);
  const PathModel path(loadPathModelJson("tests/data/oracle_path_default.json"));
  const ReachabilityParams params = defaultControllerConfig().reachability;
  Vector7d turned_away = toVector7d(kPandaReadyPose);
  turned_away[0] = 2.5;
  auto result = planPathReachability(model, path, turned_away, params);
  ASSERT_TRUE(std::holds_alternative<std::string>(result));
  const std::string& reason = std::get<std::string>(result);
  const std::size_t as_fitted = reason.find("As fitted:");
  const std::size_t turned = reason.find("Turned 180°");
  const std::size_t transit =
      reason.find("the transit from the arm's configuration to s = 0 brings joint 2 within");
  EXPECT_TRUE(as_fitted < transit && transit < turned) << reason;
}

}  // namespace
}  // namespace robdvt
