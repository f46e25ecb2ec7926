// Fuzzing every input channel of the controller during a SWEEP (issue 9): ≥ 100 000 random and
// mutated messages through the LCM bridge's own handlers (an in-process memq:// provider, no
// network), with the owner's heartbeats going on. Nothing may crash the controller, and every
// tick keeps its torques finite and within the Panda's limits, the tissue force under the
// ceiling and the probe within its speed limits, whatever the messages that decode and pass the
// arbitration make it do. The counts are printed for docs/safety.md.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "integration/lcm_fuzzer.h"
#include "sim/closed_loop_harness.h"
#include "robdvt/lcm/lcm_bridge.h"
#include "robdvt/lcm/lcm_decode.h"
#include "robdvt/lcm/path_model_lcm.h"
#include "robdvt_lcm/camera_request_t.hpp"
#include "robdvt_lcm/exam_command_t.hpp"

namespace robdvt {
namespace {

using testing::Bytes;
using testing::ClosedLoop;
using testing::encode;
using testing::Fuzzer;

constexpr std::int64_t kOwner = 1001;
constexpr std::int64_t kIntruder = 2002;

robdvt_lcm::exam_command_t commandMessage(std::int64_t owner, std::int64_t id, const char* mode) {
  robdvt_lcm::exam_command_t m{};
  m.owner_id = owner;
  m.command_id = id;
  m.mode = mode;
  m.target_orientation[1] = 1.0;
  m.target_position[0] = 0.5;
  m.target_position[2] = 0.2;
  m.f_d = 6.0;
  m.v_s = 0.015;
  m.s_end = 1.0;
  return m;
}

TEST(InputFuzz, HundredThousandMessagesDuringASweepCrashNothingAndBreakNoLimit) {
  ClosedLoop loop;
  LcmBridge bridge(*loop.loop_, loop.config_, "memq://", testing::kUrdf, testing::kTestSessionKey);
  testing::TestSigner sign;  // the fuzzed messages are signed: the decoders behind the MAC check are the target
  const PathModel oracle(loadPathModelJson("tests/data/oracle_path_default.json"));
  const Bytes path_bytes = encode(pathModelDataToLcm(oracle.data(), 1));
  std::int64_t id = 0;
  const auto send = [&](const robdvt_lcm::exam_command_t& m) {
    const Bytes b = sign(kExamCommandChannel, encode(m));
    bridge.handleMessage(kExamCommandChannel, b.data(), b.size());
  };
  const auto heartbeat = [&] {
    auto m = commandMessage(kOwner, id, "");
    m.heartbeat = true;
    send(m);
  };
  const auto tick = [&] {
    loop.tick();
    bridge.publishQueued();
  };
  const Bytes signed_path = sign(kPathModelChannel, path_bytes);
  bridge.handleMessage(kPathModelChannel, signed_path.data(), signed_path.size());
  loop.heartbeats(false);  // the owner's heartbeats go through the bridge
  tick();
  ASSERT_EQ(loop.loop_->path().id(), oracle.id());
  auto land = commandMessage(kOwner, ++id, "LAND");
  send(land);
  for (int k = 0; k < 20000 && !(loop.status().mode == ExamMode::kLand && loop.status().motion_done); ++k) {
    if (k % 20 == 0) heartbeat();
    tick();
  }
  ASSERT_TRUE(loop.status().motion_done) << "LAND did not settle";
  send(commandMessage(kOwner, ++id, "SWEEP"));
  tick();
  ASSERT_EQ(loop.status().mode, ExamMode::kSweep);

  std::vector<Bytes> commands;
  for (const char* mode : {"HOLD", "MOVE", "LAND", "SWEEP", "RETRACT", "INTERACT", "TARE"}) {
    commands.push_back(encode(commandMessage(kIntruder, 50, mode)));
    auto stale = commandMessage(kOwner, 1, mode);  // the owner's id, but an old command id
    commands.push_back(encode(stale));
  }
  robdvt_lcm::camera_request_t request{};
  request.request_id = 7;
  Fuzzer command_fuzz(commands);
  Fuzzer path_fuzz({path_bytes});
  Fuzzer request_fuzz({encode(request)});
  constexpr int kMessages = 100000;
  constexpr int kPerTick = 6;
  int sent_commands = 0, sent_paths = 0, sent_requests = 0, camera_rejected = 0;
  loop.resetWatch();
  double max_speed_in_contact = 0.0;
  for (int n = 0; n < kMessages;) {
    for (int m = 0; m < kPerTick && n < kMessages; ++m, ++n) {
      const int channel = command_fuzz.pick(20);
      if (channel < 17) {
        const Bytes b = sign(kExamCommandChannel, command_fuzz.next());
        bridge.handleMessage(kExamCommandChannel, b.data(), b.size());
        ++sent_commands;
      } else if (channel < 18) {  // 5 %: a path that still validates is IK-planned (~3 ms)
        const Bytes b = sign(kPathModelChannel, path_fuzz.next());
        bridge.handleMessage(kPathModelChannel, b.data(), b.size());
        ++sent_paths;
      } else {
        // CAMERA_REQUEST is decoded in the sensor thread with the same decodeLcmMessage.
        const Bytes b = request_fuzz.next();
        robdvt_lcm::camera_request_t decoded{};
        camera_rejected += decodeLcmMessage(b.data(), b.size(), decoded, "camera_request_t").has_value();
        ++sent_requests;
      }
    }
    if (loop.watch().ticks % 20 == 0) heartbeat();
    tick();
    const ModePhase phase = loop.status().phase;
    if (phase == ModePhase::kLanding || phase == ModePhase::kInContact ||
        phase == ModePhase::kSweeping || phase == ModePhase::kLiftOff) {
      max_speed_in_contact = std::max(max_speed_in_contact, loop.world_->probeTwist().head<3>().norm());
    }
  }
  const testing::TickWatch& w = loop.watch();
  std::printf("fuzz: %d messages in %d ticks (EXAM_COMMAND %d, PATH_MODEL %d, CAMERA_REQUEST %d); "
              "dropped commands %lld, accepted commands %lld, rejected paths %lld, accepted paths "
              "%lld, camera requests rejected %d; mode %s at s = %.3f; torque ≤ %.2f of the limit, "
              "tissue force ≤ %.2f N, probe speed ≤ %.1f mm/s (in contact phases %.1f)\n",
              kMessages, w.ticks, sent_commands, sent_paths, sent_requests,
              static_cast<long long>(bridge.droppedCommands()),
              static_cast<long long>(bridge.acceptedCommands()),
              static_cast<long long>(bridge.rejectedPaths()),
              static_cast<long long>(bridge.acceptedPaths()), camera_rejected,
              examModeName(loop.status().mode), loop.status().s, w.max_torque_ratio,
              w.max_true_force, w.max_probe_speed * 1e3, max_speed_in_contact * 1e3);
  EXPECT_TRUE(w.torques_finite);
  EXPECT_LE(w.max_torque_ratio, 1.0 + 1e-12);
  EXPECT_LT(w.max_true_force, loop.config_.safety.max_contact_force);
  EXPECT_LT(max_speed_in_contact, loop.config_.safety.max_contact_probe_speed);
  EXPECT_LT(w.max_probe_speed, loop.config_.safety.max_free_probe_speed);
  // Almost everything is dropped. What gets through is a valid command: a mutated HOLD or
  // RETRACT of the intruder whose 'takeover' byte became non-zero (anyone may stop the robot),
  // and then that new owner's commands; the limits above held whatever they asked.
  EXPECT_GT(bridge.droppedCommands(), 0.9 * sent_commands);
}

}  // namespace
}  // namespace robdvt
