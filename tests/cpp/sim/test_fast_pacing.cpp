// The --fast loop's lockstep with its commander: robot time does not run more than half a
// commander_timeout ahead of the commander's last heartbeat in any mode (here HOLD, which has no
// watchdog of its own: the owner's hold on the controller lapses after commander_timeout of
// robot time in every mode), and after kFastCommanderGrace of wall clock without a heartbeat the
// loop runs on, so that a dead commander is still detected.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "sim/closed_loop_harness.h"

namespace robdvt {
namespace {

using testing::ClosedLoop;
using Clock = std::chrono::steady_clock;

// Robot time once it has stopped advancing for 50 ms of wall clock (or after `limit` s of wall).
double robotTimeOnceStill(const ControlLoop& loop, double limit) {
  const auto deadline = Clock::now() + std::chrono::duration<double>(limit);
  double last = loop.robotTime();
  while (Clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    const double now = loop.robotTime();
    if (now == last) return now;
    last = now;
  }
  return last;
}

TEST(FastPacing, WaitsForASilentCommanderInHoldAndRunsOnAfterTheGrace) {
  ClosedLoop loop;
  ASSERT_EQ(loop.status().mode, ExamMode::kHold);
  const double half_timeout = 0.5 * loop.config_.safety.commander_timeout;  // 0.25 s
  const double start = loop.loop_->robotTime();
  loop.loop_->noteCommander(true, start);
  std::atomic<bool> stop{false};
  // s of robot time, ~0.15 s of wall clock at full speed; under the 4.1 s that fill half the
  // harness's unread sample queue (which would pause the loop too).
  constexpr double kDuration = 3.0;
  const auto wall_start = Clock::now();
  std::thread runner([&] { loop.loop_->run(kDuration, Pacing::kFast, stop); });

  // Silent: the loop stops within a tick of half a timeout past the heartbeat.
  const double held = robotTimeOnceStill(*loop.loop_, 1.5);
  EXPECT_GE(held, start + half_timeout - 0.0015);
  EXPECT_LE(held, start + half_timeout + 0.0015) << "ran ahead of a silent commander in HOLD";

  // A heartbeat lets it on to half a timeout past that heartbeat, no further.
  loop.loop_->noteCommander(true, held);
  const double held_again = robotTimeOnceStill(*loop.loop_, 1.5);
  EXPECT_GE(held_again, held + half_timeout - 0.0015);
  EXPECT_LE(held_again, held + half_timeout + 0.0015);

  // No more heartbeats: after the grace the loop runs its duration on alone.
  runner.join();
  const double wall = std::chrono::duration<double>(Clock::now() - wall_start).count();
  EXPECT_NEAR(loop.loop_->robotTime() - start, kDuration, 0.002);
  EXPECT_GE(wall, ControlLoop::kFastCommanderGrace);
}

}  // namespace
}  // namespace robdvt
