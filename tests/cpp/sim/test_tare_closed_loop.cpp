// TARE on the simulated robot: the F/T sensor's bias (known to the simulator, MujocoRobot::ftBias)
// is found in free space and removed from every later reading, and a TARE in or near contact is
// refused or stopped with its named fault.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "closed_loop_harness.h"
#include "robdvt/loop/faults.h"

namespace robdvt {
namespace {

using testing::ClosedLoop;

// The payload-compensated F/T wrench of a probe hanging still: the sensor's bias plus what the
// controller's payload model gets wrong, W(nominal) − W(true), W the payload's weight wrench in S.
Vector6d staticCompensatedWrench(const ClosedLoop& loop) {
  const Eigen::Matrix3d R_B_S = loop.world_->sensorRotation();
  return loop.robot_->ftBias() + environmentWrench(Vector6d::Zero(), R_B_S, loop.config_.payload) -
         environmentWrench(Vector6d::Zero(), R_B_S, loop.world_->payload());
}

// Mean of the controller's contact force f and of the tissue's true force over `seconds`.
std::pair<double, double> meanForces(ClosedLoop& loop, double seconds) {
  double measured = 0.0, truth = 0.0;
  int n = 0;
  const double end = loop.time() + seconds;
  while (loop.time() < end) {
    loop.tick();
    measured += loop.status().f;
    truth += loop.robot_->simulationTruth().contact_force;
    ++n;
  }
  return {measured / n, truth / n};
}

class TareTest : public ::testing::Test {
 protected:
  void SetUp() override { loop_.usePlannedPath("tests/data/oracle_path_default.json"); }
  ClosedLoop loop_;
};

TEST_F(TareTest, TheInitialBiasIsFoundAndRemoved) {
  // Known answer: the default sensor starts 0.6 N off along z_S (sensors.ft.initial_bias).
  const Vector6d initial = loop_.robot_->ftBias();
  ASSERT_NEAR(initial[2], 0.6, 1e-3);
  loop_.run(0.3);
  const auto [before, before_truth] = meanForces(loop_, 0.5);
  const double expected_before = staticCompensatedWrench(loop_)[2];
  std::printf("before TARE, in free space: f %.3f N (bias + payload model error %.3f N, truth %.3f N)\n",
              before, expected_before, before_truth);
  EXPECT_NEAR(before, expected_before, 0.01);
  EXPECT_GT(before, 0.5);

  loop_.tare();
  // The offset is the window's mean: the bias then (noise 0.02 N/√500 ≈ 1 mN, drift over the
  // 0.5 s window ≈ 2 mN: 10 mN is 5σ) plus the payload model error at this orientation.
  const Vector6d offset = loop_.status().ft_offset;
  const Vector6d expected = staticCompensatedWrench(loop_);
  std::printf("TARE offset %.3f %.3f %.3f N, %.4f %.4f %.4f N·m; true bias + payload error "
              "%.3f %.3f %.3f N, %.4f %.4f %.4f N·m\n", offset[0], offset[1], offset[2], offset[3],
              offset[4], offset[5], expected[0], expected[1], expected[2], expected[3], expected[4],
              expected[5]);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(offset[k], expected[k], 0.01) << k;
  for (int k = 3; k < 6; ++k) EXPECT_NEAR(offset[k], expected[k], 1e-3) << k;
  EXPECT_EQ(loop_.status().mode, ExamMode::kTare);
  const auto [after, after_truth] = meanForces(loop_, 0.5);
  std::printf("after TARE, in free space: f %.4f N\n", after);
  EXPECT_NEAR(after, 0.0, 0.01);

  // Landing at 6 N now presses 6 N on the tissue, not 6 − 0.6.
  loop_.command(ClosedLoop::land(6.0, 0.3));
  ASSERT_LT(loop_.runUntilDone(30.0), 30.0);
  const auto [pressed, pressed_truth] = meanForces(loop_, 1.0);
  std::printf("LAND 6 N after TARE: f %.3f N, tissue %.3f N\n", pressed, pressed_truth);
  // What is left: the bias's drift since the tare (0.005 N/√s over ~10 s: ~0.02 N, 1σ).
  EXPECT_NEAR(pressed_truth, 6.0, 0.08);
}

TEST_F(TareTest, ATareInContactIsRefusedOrStoppedAndKeepsTheOffset) {
  loop_.tare();
  const Vector6d offset = loop_.status().ft_offset;
  loop_.command(ClosedLoop::land(6.0, 0.5));
  ASSERT_LT(loop_.runUntilDone(30.0), 30.0);
  loop_.command(ClosedLoop::simple(ExamMode::kTare));
  EXPECT_EQ(loop_.status().mode, ExamMode::kLand);
  EXPECT_TRUE(loop_.status().fault_flags & kFaultTareInContact);
  EXPECT_EQ(faultNames(loop_.status().fault_flags), "tare_in_contact");
  // Pressed and held: the joint-torque estimate sees the contact even outside a contact mode,
  // once the tare has held the arm for settle_time; it stops, leaving the skin (in contact, a
  // stop is a RETRACT), and nothing zeroed the contact force away.
  loop_.command(ClosedLoop::simple(ExamMode::kHold));
  loop_.run(0.2);
  const double pressed_with = loop_.status().f;
  loop_.command(ClosedLoop::simple(ExamMode::kTare));
  loop_.run(loop_.config_.tare.settle_time + 0.01);
  EXPECT_EQ(loop_.status().mode, ExamMode::kRetract);
  EXPECT_TRUE(loop_.status().fault_flags & kFaultTareInContact);
  EXPECT_EQ(loop_.status().ft_offset, offset);
  EXPECT_GT(pressed_with, 1.0);
  EXPECT_GT(loop_.status().f, 1.0);  // still on the skin as the retract begins, force unzeroed
  loop_.run(1.0);
  EXPECT_EQ(loop_.status().ft_offset, offset);
}

TEST_F(TareTest, AHandOnTheProbeDuringTheTareStopsItWithTheOldOffset) {
  loop_.tare();
  const Vector6d offset = loop_.status().ft_offset;
  loop_.command(ClosedLoop::simple(ExamMode::kTare));
  loop_.run(0.3);
  Vector6d push = Vector6d::Zero();
  push[2] = -3.0;  // N on the handle, above the F/T sensor: only the joint torques see it
  loop_.world_->setHandWrench(push);
  loop_.runUntil([&] { return loop_.status().mode != ExamMode::kTare; }, 1.0);
  loop_.world_->setHandWrench(Vector6d::Zero());
  std::printf("hand on the probe during TARE: %s with %s\n", examModeName(loop_.status().mode),
              faultNames(loop_.status().fault_flags).c_str());
  EXPECT_EQ(loop_.status().mode, ExamMode::kFault);
  EXPECT_TRUE(loop_.status().fault_flags & kFaultTareInContact);
  EXPECT_FALSE(loop_.status().motion_done);
  EXPECT_EQ(loop_.status().ft_offset, offset);
}

}  // namespace
}  // namespace robdvt
