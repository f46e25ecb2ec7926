// PATH_OFFSET through the LCM bridge's own handler (memq://, no network): the owner's signed offset
// reaches the loop's limiter; a malformed, non-finite, oversized, unsigned, replayed or
// non-owner's one is dropped, counted and named (CONTROLLER_STATUS path_offset_rejection), and
// changes nothing; 20 000 mutated offsets crash nothing and never take the offset beyond its limits.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "integration/lcm_fuzzer.h"
#include "robdvt/lcm/lcm_bridge.h"
#include "robdvt_lcm/exam_command_t.hpp"
#include "robdvt_lcm/path_offset_t.hpp"
#include "sim/closed_loop_harness.h"

namespace robdvt {
namespace {

using testing::Bytes;
using testing::ClosedLoop;
using testing::encode;

constexpr std::int64_t kOwner = 1001;

robdvt_lcm::path_offset_t offsetMessage(std::int64_t owner, double lateral, double depth,
                                        std::int64_t clears = 0) {
  robdvt_lcm::path_offset_t m{};
  m.utime = 1;
  m.owner_id = owner;
  m.clears = clears;
  m.lateral = lateral;
  m.depth = depth;
  return m;
}

class PathOffsetInput : public ::testing::Test {
 protected:
  PathOffsetInput()
      : bridge_(*loop_.loop_, loop_.config_, "memq://", testing::kUrdf, testing::kTestSessionKey) {}

  void SetUp() override {
    // The owner claims the controller with a HOLD.
    robdvt_lcm::exam_command_t hold{};
    hold.owner_id = kOwner;
    hold.command_id = 1;
    hold.mode = "HOLD";
    hold.target_orientation[0] = 1.0;
    const Bytes b = sign_(kExamCommandChannel, encode(hold));
    bridge_.handleMessage(kExamCommandChannel, b.data(), b.size());
    loop_.tick();
    ASSERT_EQ(loop_.status().last_command_id, 1);
  }
  // The owner's heartbeat (the arbiter forgets an owner silent for commander_timeout).
  void heartbeat() {
    robdvt_lcm::exam_command_t beat{};
    beat.owner_id = kOwner;
    beat.command_id = 1;
    beat.heartbeat = true;
    const Bytes b = sign_(kExamCommandChannel, encode(beat));
    bridge_.handleMessage(kExamCommandChannel, b.data(), b.size());
  }
  void ticks(int n) {
    for (int k = 0; k < n; ++k) {
      if (k % 100 == 0) heartbeat();
      loop_.tick();
    }
  }
  void send(const Bytes& bytes) { bridge_.handleMessage(kPathOffsetChannel, bytes.data(), bytes.size()); }
  void sendSigned(const robdvt_lcm::path_offset_t& m) { send(sign_(kPathOffsetChannel, encode(m))); }
  // bridge's newest rejection contains `what`
  bool named(const std::string& what) const {
    return bridge_.pathOffsetRejection().find(what) != std::string::npos;
  }

  ClosedLoop loop_;
  LcmBridge bridge_;
  testing::TestSigner sign_;
};

TEST_F(PathOffsetInput, TheOwnersOffsetReachesTheLimiterAndBadOnesAreDroppedCountedAndNamed) {
  sendSigned(offsetMessage(kOwner, 0.004, -0.001));
  EXPECT_EQ(bridge_.acceptedPathOffsets(), 1);
  ticks(1000);  // 4.1 mm at 10 mm/s: there after 0.41 s
  EXPECT_NEAR(loop_.status().path_offset.x(), 0.004, 1e-12);
  EXPECT_NEAR(loop_.status().path_offset.y(), -0.001, 1e-12);

  int dropped = 0;
  sendSigned(offsetMessage(kOwner, std::nan(""), 0.0));
  EXPECT_EQ(bridge_.droppedPathOffsets(), ++dropped);
  EXPECT_TRUE(named("NaN")) << bridge_.pathOffsetRejection();
  sendSigned(offsetMessage(kOwner, 0.0, INFINITY));
  EXPECT_EQ(bridge_.droppedPathOffsets(), ++dropped);
  sendSigned(offsetMessage(kOwner, 0.020, 0.020));  // 28 mm
  EXPECT_EQ(bridge_.droppedPathOffsets(), ++dropped);
  EXPECT_TRUE(named("path_offset.max_total")) << bridge_.pathOffsetRejection();
  sendSigned(offsetMessage(kOwner, 0.001, 0.0, -1));
  EXPECT_EQ(bridge_.droppedPathOffsets(), ++dropped);
  EXPECT_TRUE(named("field 'clears'")) << bridge_.pathOffsetRejection();
  sendSigned(offsetMessage(2002, 0.001, 0.0));  // somebody with the key, not the owner
  EXPECT_EQ(bridge_.droppedPathOffsets(), ++dropped);
  EXPECT_TRUE(named("field 'owner_id'")) << bridge_.pathOffsetRejection();
  const Bytes good = encode(offsetMessage(kOwner, 0.001, 0.0));
  send(sign_(kPathOffsetChannel, Bytes(good.begin(), good.end() - 1)));  // cut, then signed
  EXPECT_EQ(bridge_.droppedPathOffsets(), ++dropped);
  EXPECT_TRUE(named("path_offset_t")) << bridge_.pathOffsetRejection();
  send(good);  // without this session's MAC
  EXPECT_EQ(bridge_.droppedPathOffsets(), ++dropped);
  EXPECT_EQ(bridge_.authRejections().summary().unauthenticated, 1);
  const Bytes signed_once = sign_(kPathOffsetChannel, good);
  send(signed_once);
  EXPECT_EQ(bridge_.acceptedPathOffsets(), 2);
  send(signed_once);  // a replay
  EXPECT_EQ(bridge_.droppedPathOffsets(), ++dropped);
  EXPECT_EQ(bridge_.authRejections().summary().replayed, 1);

  ticks(1000);  // only the one good offset moved it
  EXPECT_NEAR(loop_.status().path_offset.x(), 0.001, 1e-12);
  EXPECT_NEAR(loop_.status().path_offset.y(), 0.0, 1e-12);
  EXPECT_TRUE(loop_.status().path_offset.allFinite());
}

TEST_F(PathOffsetInput, TwentyThousandMutatedOffsetsCrashNothingAndStayWithinTheLimits) {
  testing::Fuzzer fuzz({encode(offsetMessage(kOwner, 0.010, 0.002)),
                        encode(offsetMessage(kOwner, -0.024, 0.0))});
  const PathOffsetLimits& limits = loop_.config_.path_offset;
  Eigen::Vector2d previous = loop_.status().path_offset;
  for (int n = 0; n < 20000; ++n) {
    send(sign_(kPathOffsetChannel, fuzz.next()));
    if (n % 4 == 0) {
      if (n % 400 == 0) heartbeat();
      loop_.tick();
      const Eigen::Vector2d offset = loop_.status().path_offset;
      ASSERT_TRUE(offset.allFinite());
      ASSERT_LE(offset.norm(), limits.max_total * (1.0 + 1e-12));
      ASSERT_LE((offset - previous).norm(), limits.max_rate * 0.001 * (1.0 + 1e-9));
      previous = offset;
    }
  }
  EXPECT_EQ(bridge_.acceptedPathOffsets() + bridge_.droppedPathOffsets(), 20000);
  EXPECT_GT(bridge_.droppedPathOffsets(), 0);
  EXPECT_GT(bridge_.acceptedPathOffsets(), 0);
}

}  // namespace
}  // namespace robdvt
