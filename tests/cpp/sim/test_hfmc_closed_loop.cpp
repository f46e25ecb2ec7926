// Hybrid force/motion control on the default phantom, along its oracle path
// (tests/data/oracle_path_default.json, made by `robdvt phantom path`).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <utility>
#include <vector>

#include "closed_loop_harness.h"
#include "robdvt/loop/faults.h"

namespace robdvt {
namespace {

using testing::ClosedLoop;

class HfmcTest : public ::testing::Test {
 protected:
  void SetUp() override {
    loop_.usePlannedPath("tests/data/oracle_path_default.json");
    loop_.tare();
  }

  void hoverAbove(double s, double height) {
    loop_.command(ClosedLoop::move(loop_.above(s, height)));
    ASSERT_LT(loop_.runUntilDone(20.0), 20.0);
  }

  // Hovers above s = 0, lands at f_d and starts sweeping to s = 1 at v_s.
  void landAndSweep(double f_d, double v_s) {
    hoverAbove(0.0, 0.01);
    loop_.command(ClosedLoop::land(f_d));
    ASSERT_LT(loop_.runUntilDone(10.0), 10.0);
    loop_.command(ClosedLoop::sweep(f_d, v_s, 0.0, 1.0));
  }

  ClosedLoop loop_;
};

TEST_F(HfmcTest, LandsAt15mmPerSecondWithLessThan1NOvershoot) {
  hoverAbove(0.0, 0.01);
  loop_.command(ClosedLoop::land(6.0));
  double peak = 0.0;
  double first_contact = -1.0;
  double peak_approach_speed = 0.0;
  // The probe's own speed along its axis (ground truth, not the commanded v_f) over the 0.2 s
  // before the tissue is first touched.
  std::vector<double> probe_speed;
  const double start = loop_.time();
  while (!loop_.status().motion_done && loop_.time() - start < 10.0) {
    loop_.tick();
    const ControllerStatus& status = loop_.status();
    peak = std::max(peak, status.f);
    if (first_contact < 0.0 && status.f > 1.0) first_contact = loop_.time();
    if (status.alpha < 1e-3) peak_approach_speed = std::max(peak_approach_speed, status.v_f);
    if (!loop_.world_->tissueContact().in_contact && first_contact < 0.0) {
      const Eigen::Vector3d n_z = loop_.world_->probePose().orientation * Eigen::Vector3d::UnitZ();
      probe_speed.push_back(n_z.dot(loop_.world_->probeTwist().head<3>()));
    }
  }
  ASSERT_GT(probe_speed.size(), 200u);
  const std::vector<double> before(probe_speed.end() - 200, probe_speed.end());
  const double mean_speed = std::accumulate(before.begin(), before.end(), 0.0) / before.size();
  const auto [slowest, fastest] = std::minmax_element(before.begin(), before.end());
  std::printf("land 6 N: overshoot %.3f N, contact after %.2f s, done after %.2f s; probe speed "
              "along z_P in the 0.2 s before contact %.2f mm/s (%.2f–%.2f)\n",
              peak - 6.0, first_contact - start, loop_.time() - start, mean_speed * 1e3,
              *slowest * 1e3, *fastest * 1e3);
  ASSERT_TRUE(loop_.status().motion_done);
  EXPECT_EQ(loop_.status().mode, ExamMode::kLand);
  EXPECT_NEAR(peak_approach_speed, 0.015, 1e-9);  // v_0 commanded before contact ...
  // ... and the probe really moves at it: the reference has moved at v_0 for 0.6 s, ~10 of the
  // impedance's time constants D/K = 46 ms, so within 5 % (joint friction the robot's own
  // compensation misses slows it by well under 1 %).
  EXPECT_NEAR(mean_speed, 0.015, 0.05 * 0.015);
  EXPECT_LT(*fastest, 1.05 * 0.015);
  EXPECT_GT(*slowest, 0.95 * 0.015);
  EXPECT_LT(peak - 6.0, 1.0);
  EXPECT_NEAR(loop_.status().f, 6.0, 0.3);
  EXPECT_NEAR(loop_.world_->tissueContact().normal_force, 6.0, 0.3);  // ground truth agrees
}

// Sweeps to s = 1 at v_s (after landAndSweep) and returns the worst force and tracking errors:
// |e_f|, the probe off the path across its axis, along the path (its position's path parameter
// minus the commanded s, in m of arc) and its orientation off the path's where it is.
struct SweepErrors {
  double max_force_error = 0.0, mean_force_error = 0.0, max_true_force_error = 0.0;
  double max_off_path = 0.0, max_along_path = 0.0, max_orientation = 0.0;
  double duration = 0.0;
};

SweepErrors sweepToTheEnd(ClosedLoop& loop, double f_d) {
  SweepErrors errors;
  double sum_error = 0.0;
  int samples = 0;
  const double start = loop.time();
  while (!loop.status().motion_done && loop.time() - start < 100.0 &&
         loop.status().mode == ExamMode::kSweep) {
    loop.tick();
    errors.max_force_error = std::max(errors.max_force_error, std::abs(loop.status().e_f));
    errors.max_true_force_error = std::max(
        errors.max_true_force_error, std::abs(loop.robot_->simulationTruth().contact_force - f_d));
    sum_error += std::abs(loop.status().e_f);
    ++samples;
    const Pose probe = loop.world_->probePose();
    const PathClosestPoint closest = loop.path_.closestPoint(probe.position, loop.status().s, 0.05);
    const Eigen::Quaterniond path_q = loop.loop_->plan().orientation(closest.s);
    const Eigen::Vector3d n_z = path_q * Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d off = probe.position - closest.position;
    errors.max_off_path = std::max(errors.max_off_path, (off - n_z * n_z.dot(off)).norm());
    errors.max_along_path = std::max(
        errors.max_along_path, std::abs(closest.s - loop.status().s) * loop.path_.pathLength());
    errors.max_orientation =
        std::max(errors.max_orientation, orientationErrorAngle(probe.orientation, path_q));
  }
  errors.mean_force_error = sum_error / samples;
  errors.duration = loop.time() - start;
  return errors;
}

TEST_F(HfmcTest, SweepsAt6NAnd15mmPerSecondWithin06N) {
  landAndSweep(6.0, 0.015);
  const SweepErrors e = sweepToTheEnd(loop_, 6.0);
  std::printf("sweep 6 N 15 mm/s: |e_f| mean %.3f max %.3f N (true max %.3f N), off path max "
              "%.2f mm, along the path max %.2f mm, orientation max %.2f°, %.1f s\n",
              e.mean_force_error, e.max_force_error, e.max_true_force_error, e.max_off_path * 1e3,
              e.max_along_path * 1e3, e.max_orientation * 180.0 / M_PI, e.duration);
  EXPECT_TRUE(loop_.status().motion_done);
  // Never faster than commanded; the plan's speed profile slows the scan where the arm moves
  // fast (around s = 0.6 on this path) and it starts and stops at scan_acceleration: together
  // less than 10 % longer here.
  const double nominal = loop_.path_.pathLength() / 0.015;
  EXPECT_GT(e.duration, nominal);
  EXPECT_LT(e.duration, 1.1 * nominal);
  EXPECT_LT(e.max_force_error, 0.6);
  EXPECT_LT(e.max_true_force_error, 0.6);
  EXPECT_LT(e.max_off_path, 2e-3);
  // Along the path the probe trails its reference where the bumps slow it (1.3 mm measured) and
  // follows the path's orientation within the bumps' tilt (1.0° measured): bounds with ~20 %
  // margin, which a damping that lags the reference by D·v_s/K (0.7 mm more) would break.
  EXPECT_LT(e.max_along_path, 1.5e-3);
  EXPECT_LT(e.max_orientation, 1.5 * M_PI / 180.0);
}

TEST_F(HfmcTest, TheBaselinesLandAndSweepTheWholePath) {
  // The constrained (log-BLF) and fundamental baselines: each lands at 6 N and sweeps the whole
  // path at 15 mm/s without a fault, within the 1 N the paper's baselines stayed in.
  for (const auto& [type, gain] : {std::pair{ForceControllerType::kConstrained, 0.0},
                                   std::pair{ForceControllerType::kFundamental, 0.005},
                                   std::pair{ForceControllerType::kFundamental, 0.015}}) {
    hoverAbove(0.0, 0.01);
    ExamCommand land = ClosedLoop::land(6.0);
    land.sets_controller = true;
    land.controller = type;
    land.controller_gain = gain;
    loop_.command(land);
    ASSERT_LT(loop_.runUntilDone(10.0), 10.0) << forceControllerName(type) << " " << gain;
    EXPECT_EQ(loop_.status().controller, type);
    loop_.command(ClosedLoop::sweep(6.0, 0.015, 0.0, 1.0));
    const SweepErrors e = sweepToTheEnd(loop_, 6.0);
    std::printf("%s (k %.3f) sweep 6 N 15 mm/s: |e_f| mean %.3f max %.3f N, true max %.3f N\n",
                forceControllerName(type), gain, e.mean_force_error, e.max_force_error,
                e.max_true_force_error);
    EXPECT_TRUE(loop_.status().motion_done) << forceControllerName(type);
    EXPECT_EQ(loop_.status().fault_flags, 0);
    EXPECT_LT(e.max_force_error, 1.0);
    EXPECT_LT(e.max_true_force_error, 1.0);
    loop_.command(ClosedLoop::simple(ExamMode::kRetract));
    ASSERT_LT(loop_.runUntilDone(10.0), 10.0);
  }
}

TEST_F(HfmcTest, ForceCeilingRetractsTheProbeFromAnObstacle) {
  hoverAbove(0.3, 0.005);
  // A free-space MOVE 35 mm into the arm: the tissue is the obstacle (its equilibrium against
  // the 1200 N/m impedance would be 20 N).
  Pose push = loop_.above(0.3, -0.03);
  loop_.command(ClosedLoop::move(push));
  double peak = 0.0;
  for (int k = 0; k < 6000 && loop_.status().mode != ExamMode::kRetract; ++k) {
    loop_.tick();
    peak = std::max(peak, loop_.status().f);
  }
  ASSERT_EQ(loop_.status().mode, ExamMode::kRetract);
  EXPECT_TRUE(loop_.status().fault_flags & kFaultForceLimit);
  loop_.runUntilDone(10.0);
  for (int k = 0; k < 500; ++k) {
    loop_.tick();
    peak = std::max(peak, loop_.status().f);
  }
  std::printf("force ceiling: peak %.2f N, after retract %.2f N\n", peak, loop_.status().f);
  EXPECT_LT(peak, 16.0);  // caught within a few ticks of crossing 15 N
  EXPECT_FALSE(loop_.world_->tissueContact().in_contact);
}

TEST_F(HfmcTest, SilentCommanderStopsTheSweepAfterItsTimeoutOfRobotTime) {
  landAndSweep(6.0, 0.02);
  loop_.run(1.0);  // heartbeats every tick
  loop_.heartbeats(false);
  const double silent_since = loop_.time();
  const double s_at_silence = loop_.status().s;
  loop_.runUntil([&] { return loop_.status().mode != ExamMode::kSweep; }, 2.0);
  const double reaction = loop_.time() - silent_since;
  std::printf("watchdog: RETRACT %.3f s of robot time after the last heartbeat\n", reaction);
  EXPECT_EQ(loop_.status().mode, ExamMode::kRetract);
  EXPECT_TRUE(loop_.status().fault_flags & kFaultWatchdog);
  EXPECT_NEAR(reaction, loop_.config_.safety.commander_timeout, 2.5e-3);
  loop_.runUntilDone(10.0);
  EXPECT_FALSE(loop_.world_->tissueContact().in_contact);
  // s moved on only while the watchdog waited: 0.5 s at 20 mm/s.
  EXPECT_LT((loop_.status().s - s_at_silence) * loop_.path_.pathLength(), 0.02 * 0.51);
}

TEST_F(HfmcTest, ImpedanceBaselinesPressWithTheirSpringOffset) {
  // The plain impedance (its reference f_d / K_z beyond the 6 mm offset path, no force input)
  // and its feed-forward variant (f_d fed forward towards the offset path) rest where
  // f = f_d + 100 N/m · (6 mm − indentation): 6 N into the default tissue is ~4 mm, +0.2 N.
  for (ForceControllerType type :
       {ForceControllerType::kImpedance, ForceControllerType::kImpedanceFeedForward}) {
    hoverAbove(0.0, 0.01);
    ExamCommand command = ClosedLoop::land(6.0);
    command.sets_controller = true;
    command.controller = type;
    loop_.command(command);
    ASSERT_LT(loop_.runUntilDone(15.0), 15.0) << forceControllerName(type);
    EXPECT_EQ(loop_.status().controller, type);
    const double indentation = loop_.world_->tissueContact().indentation;
    std::printf("%s at 6 N: f %.3f N, indentation %.2f mm\n", forceControllerName(type),
                loop_.status().f, indentation * 1e3);
    EXPECT_NEAR(loop_.status().f, 6.0 + 100.0 * (0.006 - indentation), 0.15) << forceControllerName(type);
    loop_.command(ClosedLoop::simple(ExamMode::kRetract));
    ASSERT_LT(loop_.runUntilDone(10.0), 10.0);
  }
}

TEST(HfmcWithoutPath, LandWithoutAPathIsIgnoredAndFlagged) {
  ClosedLoop bare;
  bare.command(ClosedLoop::land(6.0));
  EXPECT_EQ(bare.status().mode, ExamMode::kHold);
  EXPECT_TRUE(bare.status().fault_flags & kFaultNoPath);
}

}  // namespace
}  // namespace robdvt
