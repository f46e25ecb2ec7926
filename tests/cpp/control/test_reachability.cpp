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

// The default oracle path's first probe pose as fitted is 2.8 rad about the probe axis from the
// ready pose's (its IK from the ready pose has joint 7 at −2.03 rad, the ready pose 0.79 rad);
// turned 180° about that axis it is 0.4 rad from it. The planned first posture is the near one.
TEST(PathReachability, TheDefaultOraclePathIsTakenFromTheReadyPoseInTheOrientationNearestTheArm) {
  KdlModel model(kUrdf);
  const PathModel path(loadPathModelJson("tests/data/oracle_path_default.json"));
  const ReachabilityParams params = defaultControllerConfig().reachability;
  const Vector7d ready = toVector7d(kPandaReadyPose);
  const IkResult as_fitted = solveInverseKinematics(model, {path.position(0.0), path.orientation(0.0)},
                                                    ready, pandaJointRange(), IkParams{});
  ASSERT_TRUE(as_fitted.converged);
  EXPECT_GT(std::abs(as_fitted.q[6] - ready[6]), 2.5);
  auto result = planPathReachability(model, path, ready, params);
  ASSERT_TRUE(std::holds_alternative<PathPlan>(result)) << std::get<std::string>(result);
  const PathPlan& plan = std::get<PathPlan>(result);
  std::printf("default path: flipped %d, first joint 7 %.3f rad, min joint margin %.3f rad, "
              "min manipulability %.4f\n",
              plan.flipped, plan.posture[0][6], plan.min_margin, plan.min_manipulability);
  EXPECT_TRUE(plan.flipped);
  EXPECT_LT(std::abs(plan.posture[0][6] - ready[6]), 0.5);
  EXPECT_GE(plan.min_margin, params.margin);
  EXPECT_EQ(plan.samples, params.samples);
  // Each posture puts the probe on the path, turned half a turn about its axis.
  for (int k = 0; k < plan.samples; ++k) {
    const double s = static_cast<double>(k) / (plan.samples - 1);
    Eigen::Isometry3d T;
    model.pose(plan.postureAt(s), T);
    EXPECT_LT((T.translation() - path.position(s)).norm(), 1e-4) << s;
    EXPECT_LT(orientationErrorAngle(Eigen::Quaterniond(T.rotation()), plan.orientation(s)), 1e-3) << s;
  }
}

// From an arm configured near either solution for the default path's start, as fitted (joint 7
// at −2.03 rad) or turned (1.17 rad), that one is the first posture: the transit is the shortest.
TEST(PathReachability, TheFirstPostureIsTheSolutionNearestTheArm) {
  KdlModel model(kUrdf);
  const PathModel path(loadPathModelJson("tests/data/oracle_path_default.json"));
  const ReachabilityParams params = defaultControllerConfig().reachability;
  const Vector7d ready = toVector7d(kPandaReadyPose);
  const IkResult as_fitted = solveInverseKinematics(model, {path.position(0.0), path.orientation(0.0)},
                                                    ready, pandaJointRange(), IkParams{});
  const auto from_ready = planPathReachability(model, path, ready, params);
  ASSERT_TRUE(as_fitted.converged && std::holds_alternative<PathPlan>(from_ready));
  const Vector7d turned = std::get<PathPlan>(from_ready).posture[0];
  const Vector7d nudge = (Vector7d() << 0.03, -0.03, 0.03, 0.03, -0.03, 0.03, -0.03).finished();
  for (const auto& [solution, flipped] : {std::pair{as_fitted.q, false}, std::pair{turned, true}}) {
    auto result = planPathReachability(model, path, solution + nudge, params);
    ASSERT_TRUE(std::holds_alternative<PathPlan>(result)) << std::get<std::string>(result);
    const PathPlan& plan = std::get<PathPlan>(result);
    EXPECT_EQ(plan.flipped, flipped);
    EXPECT_LT((plan.posture[0] - solution).cwiseAbs().maxCoeff(), 0.1)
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
