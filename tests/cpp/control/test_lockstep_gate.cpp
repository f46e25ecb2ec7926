// LockstepGate (loop/lockstep_gate.h), fed by hand as the sensor thread and the LCM bridge feed
// it: when the loop must wait, for whom, and that a silent participant is dropped after its
// wall-clock timeout (never a hang).
#include <gtest/gtest.h>

#include <chrono>
#include <stdexcept>
#include <thread>

#include "robdvt/loop/lockstep_gate.h"

namespace robdvt {
namespace {

constexpr double kPeriod = 0.001;

LockstepParams params(double timeout = 5.0) {
  LockstepParams p;
  p.commander_lag = 0.020;
  p.segmenter_lag = 0.025;
  p.participant_timeout = timeout;
  return p;
}

// A commander far ahead: the commander gate never holds (nor the wall-clock pacing).
void attended(LockstepGate& gate) { gate.noteCommanderAck(1e9); }

TEST(LockstepGate, WithoutACommanderRobotTimeRunsNoFasterThanTheWallClock) {
  LockstepGate gate(params(), kPeriod);
  EXPECT_FALSE(gate.holds(0.0));   // from here on
  EXPECT_TRUE(gate.holds(100.0));  // 100 s of robot time in no wall time
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_FALSE(gate.holds(0.010));
  attended(gate);
  EXPECT_FALSE(gate.holds(100.0));  // a commander takes part: as fast as it answers
  EXPECT_EQ(gate.counters().waits, 0);  // pacing is not a wait for a participant
}

TEST(LockstepGate, WaitsForADueFrameToBeRendered) {
  LockstepGate gate(params(), kPeriod);
  attended(gate);
  gate.noteUsFrameDue(0, 1.0);
  EXPECT_FALSE(gate.holds(1.025));  // the sensor thread has until 1.0 + segmenter_lag
  EXPECT_TRUE(gate.holds(1.026));
  gate.noteUsFramePublished(0, 1.0);
  gate.noteUsFrameDue(1, 1.0 + 1.0 / 30.0);
  EXPECT_FALSE(gate.holds(1.026));  // no segmenter takes part: published is enough
}

TEST(LockstepGate, WaitsForTheSegmenterToAnswerEachFrameWithinItsLag) {
  LockstepGate gate(params(), kPeriod);
  attended(gate);
  gate.noteSegmenterAck(-1);  // takes part
  gate.noteUsFrameDue(0, 1.0);
  gate.noteUsFramePublished(0, 1.0);
  gate.noteUsFrameDue(1, 1.0 + 1.0 / 30.0);
  EXPECT_FALSE(gate.holds(1.020));
  EXPECT_TRUE(gate.holds(1.026));  // frame 0 unanswered past 1.0 + 0.025
  gate.noteSegmenterAck(0);
  EXPECT_FALSE(gate.holds(1.026));
  // Frame 1 due at 1.0333: rendered and answered by 1.0583.
  EXPECT_FALSE(gate.holds(1.058));
  EXPECT_TRUE(gate.holds(1.059));
  gate.noteUsFramePublished(1, 1.034);
  EXPECT_TRUE(gate.holds(1.060));  // published, not answered
  gate.noteSegmenterAck(1);
  EXPECT_FALSE(gate.holds(1.060));
  gate.noteSegmenterLeaving();
  gate.noteUsFramePublished(2, 1.067);
  EXPECT_FALSE(gate.holds(2.0));  // it left: frames need no answer
}

TEST(LockstepGate, KeepsRobotTimeWithinTheCommanderLagOfItsAck) {
  LockstepGate gate(params(), kPeriod);
  gate.noteCommanderAck(2.0);
  EXPECT_FALSE(gate.holds(2.020));
  EXPECT_TRUE(gate.holds(2.021));
  gate.noteCommanderAck(1.5);  // an older ack (reordered) does not move it back
  gate.noteCommanderAck(2.010);
  EXPECT_FALSE(gate.holds(2.021));
  gate.noteCommanderLeaving();
  EXPECT_FALSE(gate.holds(2.030));  // left: paced by the wall clock from here
  const LockstepCounters counters = gate.counters();
  EXPECT_EQ(counters.commander_acks, 3);
  EXPECT_EQ(counters.waits, 1);
}

TEST(LockstepGate, DropsASilentParticipantAfterItsTimeoutAndTakesItBackOnItsNextAck) {
  LockstepGate gate(params(0.05), kPeriod);
  gate.noteCommanderAck(0.0);
  const auto start = std::chrono::steady_clock::now();
  while (gate.holds(1.0)) {
    ASSERT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(5)) << "a hang";
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  EXPECT_GE(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 0.05);
  EXPECT_EQ(gate.counters().commander_drops, 1);
  EXPECT_FALSE(gate.holds(1.0));  // robot time runs on (at the wall clock's pace)
  gate.noteCommanderAck(2.0);     // alive again: it takes part again
  EXPECT_TRUE(gate.holds(2.5));
  EXPECT_GT(gate.counters().wait_wall_s, 0.04);
}

TEST(LockstepGate, AnAckDuringAWaitRestartsTheTimeout) {
  LockstepGate gate(params(0.2), kPeriod);
  gate.noteCommanderAck(0.0);
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < 6; ++i) {  // 0.3 s in all, acked every 0.05 s without catching up
    EXPECT_TRUE(gate.holds(1.0));
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    gate.noteCommanderAck(0.001 * (i + 1));
  }
  EXPECT_GT(std::chrono::steady_clock::now() - start, std::chrono::milliseconds(250));
  EXPECT_TRUE(gate.holds(1.0));
  EXPECT_EQ(gate.counters().commander_drops, 0);
}

TEST(LockstepGate, RefusesLagsBelowTwoControlPeriods) {
  LockstepParams p = params();
  p.commander_lag = 0.001;
  EXPECT_THROW(LockstepGate(p, kPeriod), std::invalid_argument);
}

}  // namespace
}  // namespace robdvt
