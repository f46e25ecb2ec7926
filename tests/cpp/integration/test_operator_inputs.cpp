// The clinician's inputs over LCM, without a network (the handlers called directly, memq://):
// PEDAL through the bridge, SIM_OPERATOR_WRENCH through its subscriber into the simulated hand,
// the --fast loop's lockstep with the clinician, and 40 000 random and mutated messages on both
// channels during INTERACT: malformed ones are dropped and counted, nothing crashes, the torques
// stay finite and within the Panda's limits.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <thread>

#include "integration/lcm_fuzzer.h"
#include "robdvt/lcm/lcm_bridge.h"
#include "robdvt/sim_lcm/operator_wrench_subscriber.h"
#include "robdvt_lcm/pedal_t.hpp"
#include "robdvt_lcm/wrench_t.hpp"
#include "sim/closed_loop_harness.h"

namespace robdvt {
namespace {

using testing::Bytes;
using testing::ClosedLoop;
using testing::encode;
using testing::Fuzzer;

Bytes pedalBytes(bool pressed) {
  robdvt_lcm::pedal_t message{};
  message.utime = 42;
  message.pressed = pressed;
  return encode(message);
}

robdvt_lcm::wrench_t wrenchMessage(double robot_time, const Eigen::Vector3d& force, double hold) {
  robdvt_lcm::wrench_t message{};
  message.utime = static_cast<std::int64_t>(std::llround(robot_time * 1e6));
  for (int k = 0; k < 3; ++k) message.force[k] = force[k];
  message.hold = hold;
  return message;
}

TEST(PedalInput, EveryMessageStampsThePedalAndAMalformedOneIsDroppedAndCounted) {
  ClosedLoop loop;
  LcmBridge bridge(*loop.loop_, loop.config_, "memq://", testing::kUrdf, testing::kTestSessionKey);
  testing::TestSigner sign;
  const Bytes pressed = sign(kPedalChannel, pedalBytes(true));
  bridge.handleMessage(kPedalChannel, pressed.data(), pressed.size());
  loop.tick();
  EXPECT_TRUE(loop.status().pedal_pressed);
  // Signed after they were cut or padded: the decoder, not the MAC check, drops them.
  const Bytes truncated = sign(kPedalChannel, Bytes(pressed.begin(), pressed.end() - 1));
  Bytes padded = pressed;
  padded.push_back(0);
  padded = sign(kPedalChannel, padded);
  for (const Bytes& bad : {truncated, padded, Bytes{}}) {
    bridge.handleMessage(kPedalChannel, bad.data(), bad.size());
  }
  EXPECT_EQ(bridge.droppedPedalMessages(), 3);
  loop.tick();
  EXPECT_TRUE(loop.status().pedal_pressed);  // the bad ones changed nothing
  const Bytes released = sign(kPedalChannel, pedalBytes(false));
  bridge.handleMessage(kPedalChannel, released.data(), released.size());
  loop.tick();
  EXPECT_FALSE(loop.status().pedal_pressed);
  EXPECT_EQ(bridge.pedalMessages(), 2);
}

TEST(OperatorWrench, AValidWrenchIsPostedUntilItsHoldAndABadOneIsDroppedNamingTheField) {
  ClosedLoop loop;
  HandWrenchInput input;
  AuthRejections rejections;
  OperatorWrenchSubscriber subscriber(input, *loop.loop_, "memq://", testing::kTestSessionKey,
                                      rejections);
  testing::TestSigner sign;
  loop.run(0.1);
  const double now = loop.loop_->robotTime();
  const auto send = [&](const robdvt_lcm::wrench_t& m) {
    const Bytes b = sign(kSimOperatorWrenchChannel, encode(m));
    return subscriber.handleMessage(b.data(), b.size());
  };
  EXPECT_FALSE(send(wrenchMessage(now, {1.0, 2.0, 3.0}, 0.01)));
  EXPECT_EQ(input.wrenchAt(now + 0.005).head<3>(), Eigen::Vector3d(1.0, 2.0, 3.0));
  EXPECT_EQ(input.wrenchAt(now + 0.011).head<3>(), Eigen::Vector3d::Zero());
  // A stamp from the future cannot make a wrench outlive its hold.
  EXPECT_FALSE(send(wrenchMessage(now + 100.0, {1.0, 0.0, 0.0}, 0.01)));
  EXPECT_EQ(input.wrenchAt(now + 0.011).head<3>(), Eigen::Vector3d::Zero());
  EXPECT_EQ(subscriber.received(), 2);

  auto message = wrenchMessage(now, {0.0, 150.0, 0.0}, 0.01);
  EXPECT_NE(send(message).value_or("").find("field 'force'"), std::string::npos);
  message = wrenchMessage(now, {1.0, 0.0, 0.0}, 0.01);
  message.torque[2] = 25.0;
  EXPECT_NE(send(message).value_or("").find("field 'torque'"), std::string::npos);
  message = wrenchMessage(now, {1.0, 0.0, 0.0}, 2.0);
  EXPECT_NE(send(message).value_or("").find("field 'hold'"), std::string::npos);
  message = wrenchMessage(now, {std::nan(""), 0.0, 0.0}, 0.01);
  EXPECT_NE(send(message).value_or("").find("NaN"), std::string::npos);
  const Bytes good = encode(wrenchMessage(now, {1.0, 0.0, 0.0}, 0.01));
  const Bytes cut = sign(kSimOperatorWrenchChannel, Bytes(good.begin(), good.end() - 3));
  EXPECT_NE(subscriber.handleMessage(cut.data(), cut.size()).value_or("").find("wrench_t"), std::string::npos);
  EXPECT_EQ(subscriber.dropped(), 5);
  EXPECT_EQ(subscriber.received(), 2);
}

TEST(OperatorWrench, AFastLoopWaitsForTheClinicianAndRunsOnWhenItLetsGo) {
  ClosedLoop loop;
  HandWrenchInput input;
  loop.robot_->setHandWrenchInput(&input);
  loop.loop_->addFastPacingGate(&input);
  std::atomic<bool> stop{false};
  const double start = loop.loop_->robotTime();
  constexpr double kHold = 0.01;  // s of robot time per answer
  input.post(Vector6d::Zero(), start + kHold, false);
  std::thread runner([&] { loop.loop_->run(2.0, Pacing::kFast, stop); });
  double until = start + kHold;
  for (int k = 0; k < 5; ++k) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    while (loop.loop_->robotTime() < until - 0.0005 && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));  // the clinician is slow
    const double waited_at = loop.loop_->robotTime();
    EXPECT_GE(waited_at, until - 0.0005);
    EXPECT_LE(waited_at, until + 0.0015) << "ran past the clinician's answer";
    until = waited_at + kHold;
    input.post(Vector6d::Zero(), until, false);
  }
  input.post(Vector6d::Zero(), until, true);  // lets go: the loop runs its 2 s on alone
  runner.join();
  EXPECT_NEAR(loop.loop_->robotTime() - start, 2.0, 0.002);
}

TEST(OperatorInputsFuzz, FortyThousandPedalAndWrenchMessagesDuringInteractCrashNothing) {
  ClosedLoop loop;
  loop.usePlannedPath("tests/data/oracle_path_default.json");
  HandWrenchInput input;
  loop.robot_->setHandWrenchInput(&input);
  LcmBridge bridge(*loop.loop_, loop.config_, "memq://", testing::kUrdf, testing::kTestSessionKey);
  OperatorWrenchSubscriber subscriber(input, *loop.loop_, "memq://", testing::kTestSessionKey,
                                      bridge.authRejections());
  testing::TestSigner sign;  // the fuzzed messages are signed: the decoders are the target
  loop.command(ClosedLoop::land(4.0, 0.3));
  ASSERT_LT(loop.runUntilDone(30.0), 30.0);
  ExamCommand interact;
  interact.mode = ExamMode::kInteract;
  interact.f_d = 4.0;
  interact.s_start = 0.3;
  loop.command(interact);
  ASSERT_EQ(loop.status().mode, ExamMode::kInteract);

  const Eigen::Vector3d along = loop.loop_->plan().sample(0.3).position_ds.normalized();
  Fuzzer pedal_fuzz({pedalBytes(true), pedalBytes(false)});
  Fuzzer wrench_fuzz({encode(wrenchMessage(loop.time(), 1.5 * along, 0.01)),
                      encode(wrenchMessage(loop.time(), Eigen::Vector3d(0, 0, -2.0), 0.0))});
  constexpr int kMessages = 40000;
  int pedals = 0, wrenches = 0;
  loop.resetWatch();
  for (int n = 0; n < kMessages; ++n) {
    if (n % 2 == 0) {
      const Bytes b = sign(kPedalChannel, pedal_fuzz.next());
      bridge.handleMessage(kPedalChannel, b.data(), b.size());
      ++pedals;
    } else {
      const Bytes b = sign(kSimOperatorWrenchChannel, wrench_fuzz.next());
      subscriber.handleMessage(b.data(), b.size());
      ++wrenches;
    }
    if (n % 4 == 3) loop.tick();
  }
  const testing::TickWatch& w = loop.watch();
  std::printf("operator inputs fuzz: %d PEDAL (%lld dropped), %d SIM_OPERATOR_WRENCH (%lld dropped, "
              "%lld applied) in %d ticks; mode %s, s = %.3f; torque ≤ %.2f of the limit, tissue "
              "force ≤ %.2f N\n", pedals, static_cast<long long>(bridge.droppedPedalMessages()),
              wrenches, static_cast<long long>(subscriber.dropped()),
              static_cast<long long>(subscriber.received()), w.ticks,
              examModeName(loop.status().mode), loop.status().s, w.max_torque_ratio, w.max_true_force);
  EXPECT_TRUE(w.torques_finite);
  EXPECT_LE(w.max_torque_ratio, 1.0 + 1e-12);
  EXPECT_GT(bridge.droppedPedalMessages(), pedals / 2);
  EXPECT_GT(subscriber.dropped(), wrenches / 2);
  EXPECT_EQ(bridge.pedalMessages() + bridge.droppedPedalMessages(), pedals);
  EXPECT_EQ(subscriber.received() + subscriber.dropped(), wrenches);
}

}  // namespace
}  // namespace robdvt
