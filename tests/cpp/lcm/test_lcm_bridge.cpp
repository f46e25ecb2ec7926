// EXAM_COMMAND decoding: a malformed or invalid message is rejected with a reason naming the
// problem, never thrown or crashed on; a good one becomes an ExamCommand.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "robdvt/lcm/lcm_bridge.h"
#include "robdvt/loop/command_arbiter.h"
#include "robdvt_lcm/exam_command_t.hpp"

namespace robdvt {
namespace {

robdvt_lcm::exam_command_t moveMessage() {
  robdvt_lcm::exam_command_t message{};
  message.utime = 123;
  message.owner_id = 77;
  message.command_id = 5;
  message.mode = "MOVE";
  message.target_position[0] = 0.45;
  message.target_position[2] = 0.2;
  message.target_orientation[1] = 1.0;  // probe pointing down: 180° about x
  message.max_speed = 0.05;
  message.s_end = 1.0;
  return message;
}

std::vector<uint8_t> encode(const robdvt_lcm::exam_command_t& message) {
  std::vector<uint8_t> bytes(message.getEncodedSize());
  message.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  return bytes;
}

const ControllerConfig kConfig = defaultControllerConfig();

std::string rejection(const robdvt_lcm::exam_command_t& message) {
  const auto bytes = encode(message);
  const auto result = decodeExamCommand(bytes.data(), static_cast<int>(bytes.size()), kConfig);
  const auto* rejection = std::get_if<CommandRejection>(&result);
  if (rejection && !rejection->reason.empty() && rejection->reason.find("exam_command_t") == std::string::npos) {
    EXPECT_EQ(rejection->kind, RejectionKind::kInvalidField) << rejection->reason;
  }
  return rejection ? rejection->reason : std::string();
}

TEST(DecodeExamCommand, AcceptsAValidMove) {
  const auto bytes = encode(moveMessage());
  const auto result = decodeExamCommand(bytes.data(), static_cast<int>(bytes.size()), kConfig);
  ASSERT_TRUE(std::holds_alternative<ExamCommand>(result));
  const ExamCommand& command = std::get<ExamCommand>(result);
  EXPECT_EQ(command.mode, ExamMode::kMove);
  EXPECT_EQ(command.command_id, 5);
  EXPECT_DOUBLE_EQ(command.target.position.x(), 0.45);
  EXPECT_DOUBLE_EQ(command.target.orientation.x(), 1.0);
  EXPECT_DOUBLE_EQ(command.max_speed, 0.05);
}

TEST(DecodeExamCommand, AcceptsATareWithoutFurtherFields) {
  auto message = moveMessage();
  message.mode = "TARE";
  const auto bytes = encode(message);
  const auto result = decodeExamCommand(bytes.data(), static_cast<int>(bytes.size()), kConfig);
  ASSERT_TRUE(std::holds_alternative<ExamCommand>(result));
  EXPECT_EQ(std::get<ExamCommand>(result).mode, ExamMode::kTare);
}

TEST(DecodeExamCommand, RejectsTruncatedAndRandomBytes) {
  const auto bytes = encode(moveMessage());
  for (int size : {0, 4, 8, static_cast<int>(bytes.size()) - 1}) {
    const auto result = decodeExamCommand(bytes.data(), size, kConfig);
    ASSERT_TRUE(std::holds_alternative<CommandRejection>(result)) << size;
    EXPECT_NE(std::get<CommandRejection>(result).reason.find("exam_command_t"), std::string::npos);
    EXPECT_EQ(std::get<CommandRejection>(result).kind, RejectionKind::kMalformed);
  }
  std::mt19937 rng(1);
  for (int trial = 0; trial < 1000; ++trial) {
    std::vector<uint8_t> noise(1 + rng() % 300);
    for (auto& byte : noise) byte = static_cast<uint8_t>(rng());
    const auto result = decodeExamCommand(noise.data(), static_cast<int>(noise.size()), kConfig);
    EXPECT_TRUE(std::holds_alternative<CommandRejection>(result));
  }
}

TEST(DecodeExamCommand, NamesTheBadField) {
  auto message = moveMessage();
  message.mode = "DANCE";
  EXPECT_NE(rejection(message).find("field 'mode': unknown mode 'DANCE'"), std::string::npos);

  message = moveMessage();
  message.mode = "FAULT";
  EXPECT_NE(rejection(message).find("field 'mode': FAULT cannot be commanded"), std::string::npos);

  message = moveMessage();
  message.mode = "INTERACT";
  message.f_d = 4.0;
  message.s_start = 0.3;
  EXPECT_EQ(rejection(message), "");
  message.f_d = 13.0;  // above the fixture's f_max (12 N)
  EXPECT_NE(rejection(message).find("field 'f_d': expected the virtual fixture's starting force"),
            std::string::npos);
  message.f_d = 4.0;
  message.s_start = -0.1;
  EXPECT_NE(rejection(message).find("field 's_start'"), std::string::npos);

  message = moveMessage();
  message.mode = "SWEEP";
  message.f_d = 6.0;
  message.v_s = 0.05;  // above the 30 mm/s automatic scan speed limit
  EXPECT_NE(rejection(message).find("field 'v_s'"), std::string::npos);
  message.v_s = 0.015;
  EXPECT_EQ(rejection(message), "");
  message.f_d = 16.0;  // above the 15 N ceiling
  EXPECT_NE(rejection(message).find("field 'f_d'"), std::string::npos);
  message.f_d = 1.5;   // below contact_filter.f_high (2 N): the force would limit-cycle
  EXPECT_EQ(rejection(message),
            "field 'f_d': expected a contact force in [2 (contact_filter.f_high), 15 "
            "(safety.max_contact_force)) N, got 1.5");
  message.f_d = 2.0;
  EXPECT_EQ(rejection(message), "");
  message.f_d = 6.0;
  message.s_end = 1.5;
  EXPECT_NE(rejection(message).find("s_end"), std::string::npos);

  message = moveMessage();
  message.controller = "pid";
  EXPECT_NE(rejection(message).find("field 'controller': unknown controller 'pid' (expected "
                                    "proposed, constrained, impedance, fundamental, impedance_ff)"),
            std::string::npos);

  message = moveMessage();
  message.target_position[1] = std::nan("");
  EXPECT_NE(rejection(message).find("NaN or infinite"), std::string::npos);

  message = moveMessage();
  message.target_orientation[1] = 0.5;
  EXPECT_NE(rejection(message).find("field 'target_orientation'"), std::string::npos);

  message = moveMessage();
  message.target_position[0] = 1.5;
  EXPECT_NE(rejection(message).find("field 'target_position'"), std::string::npos);

  message = moveMessage();
  message.max_speed = -1.0;
  EXPECT_NE(rejection(message).find("field 'max_speed'"), std::string::npos);

}

TEST(NamedRejection, KeepsACommandsReasonWhenItsOwnHeartbeatIsRefusedAfterIt) {
  NamedRejection named;
  named.record({RejectionKind::kOwnedByAnother, "owner 1 holds the controller", 2, 1, false});
  // Commander 2's heartbeat for the refused command crossed the status naming the refusal.
  named.record({RejectionKind::kOwnedByAnother, "heartbeat from 2, but owner 1 holds it", 2, 1, true});
  EXPECT_EQ(named.reason, "owner 1 holds the controller");
  EXPECT_EQ(named.kind, RejectionKind::kOwnedByAnother);
  EXPECT_EQ(named.owner_id, 2);
  EXPECT_EQ(named.command_id, 1);
  named.record({RejectionKind::kInvalidField, "field 'f_d': must be in [0, 20] N", 2, 5, false});
  // A heartbeat keeper's heartbeat for an earlier command, sent as the refused one went out.
  named.record({RejectionKind::kUnknownHeartbeat,
                "heartbeat for command 4, but the last accepted command of owner 2 is 4", 2, 4, true});
  EXPECT_EQ(named.reason, "field 'f_d': must be in [0, 20] N");
  EXPECT_EQ(named.kind, RejectionKind::kInvalidField);
  EXPECT_EQ(named.command_id, 5);
  // Any other refusal is named: another command, another commander's heartbeat.
  named.record({RejectionKind::kNotOwner, "heartbeat from 3, which does not own the controller", 3, 1, true});
  EXPECT_EQ(named.owner_id, 3);
  EXPECT_EQ(named.kind, RejectionKind::kNotOwner);
  named.record({RejectionKind::kStaleCommandId, "field 'command_id': 1 is not above", 3, 1, false});
  EXPECT_EQ(named.reason, "field 'command_id': 1 is not above");
  named.record({RejectionKind::kUnknownHeartbeat, "heartbeat for command 2", 3, 2, true});
  EXPECT_EQ(named.reason, "heartbeat for command 2");
}

}  // namespace
}  // namespace robdvt

namespace robdvt {
namespace {

// Issue 9 finding 1: a 142-byte HOLD whose `mode` length field is overwritten with 0 or
// 0xFFFFFFFF made the generated decoder throw std::length_error in the LCM thread (rc 134).
// (201 bytes now: owner_id, the two flags, INTERACT's detent flag and the 48-byte authentication
// trailer were added.)
TEST(DecodeExamCommand, SurvivesAnyLengthInTheModeStringField) {
  robdvt_lcm::exam_command_t hold{};
  hold.owner_id = 9;
  hold.command_id = 1;
  hold.mode = "HOLD";
  std::vector<uint8_t> bytes = encode(hold);
  ASSERT_EQ(bytes.size(), 201u);
  constexpr std::size_t kModeLengthAt = 8 + 8 + 8 + 8 + 1 + 1;  // fingerprint, utime, ids, flags
  for (const std::uint32_t length : {0u, 0xFFFFFFFFu, 0x7FFFFFFFu, 0x80000000u, 6u}) {
    std::vector<uint8_t> corrupted = bytes;
    for (int i = 0; i < 4; ++i) corrupted[kModeLengthAt + i] = static_cast<uint8_t>(length >> (24 - 8 * i));
    const auto result = decodeExamCommand(corrupted.data(), static_cast<int>(corrupted.size()), kConfig);
    ASSERT_TRUE(std::holds_alternative<CommandRejection>(result)) << length;
    EXPECT_NE(std::get<CommandRejection>(result).reason.find("exam_command_t"), std::string::npos);
  }
}

TEST(DecodeExamCommand, CarriesInteractsDetentFlag) {
  robdvt_lcm::exam_command_t interact{};
  interact.owner_id = 3;
  interact.command_id = 1;
  interact.mode = "INTERACT";
  interact.f_d = 3.0;
  interact.s_start = 0.4;
  for (const bool detent : {true, false}) {
    interact.detent = detent;
    const std::vector<uint8_t> bytes = encode(interact);
    const auto result = decodeExamCommand(bytes.data(), static_cast<int>(bytes.size()), kConfig);
    ASSERT_TRUE(std::holds_alternative<ExamCommand>(result));
    EXPECT_EQ(std::get<ExamCommand>(result).detent, detent);
    EXPECT_EQ(std::get<ExamCommand>(result).s_start, 0.4);
  }
}

TEST(DecodeExamCommand, NamesTheOwnerAndTheTakeoverRule) {
  auto message = moveMessage();
  message.owner_id = 0;
  EXPECT_NE(rejection(message).find("field 'owner_id'"), std::string::npos);
  message = moveMessage();
  message.takeover = true;  // only HOLD or RETRACT may take over
  EXPECT_NE(rejection(message).find("field 'takeover'"), std::string::npos);
  message.mode = "RETRACT";
  EXPECT_EQ(rejection(message), "");
  // A heartbeat carries no command: its other fields are not read.
  message = moveMessage();
  message.heartbeat = true;
  message.mode = "DANCE";
  message.f_d = std::nan("");
  EXPECT_EQ(rejection(message), "");
}

ExamCommand commandFrom(std::int64_t owner, std::int64_t id, ExamMode mode = ExamMode::kSweep,
                        bool heartbeat = false, bool takeover = false) {
  ExamCommand command;
  command.owner_id = owner;
  command.command_id = id;
  command.mode = mode;
  command.heartbeat = heartbeat;
  command.takeover = takeover;
  return command;
}

TEST(CommandArbiter, OneOwnerAtATimeWithIncreasingIdsAndHeartbeatsThatAreNotCommands) {
  CommandArbiter arbiter(0.5);
  using V = CommandArbiter::Verdict;
  const auto unowned = arbiter.judge(commandFrom(1, 10, ExamMode::kHold, true), 0.0);
  EXPECT_EQ(unowned.verdict, V::kRejected);
  EXPECT_EQ(unowned.kind, RejectionKind::kNotOwner);
  EXPECT_EQ(arbiter.judge(commandFrom(1, 10), 0.0).verdict, V::kCommand);  // claims
  EXPECT_EQ(arbiter.owner(0.1), 1);
  EXPECT_EQ(arbiter.judge(commandFrom(1, 10, ExamMode::kSweep, true), 0.1).verdict, V::kHeartbeat);
  // A repeated or lower id is not a new command, and a heartbeat for another id is refused.
  EXPECT_EQ(arbiter.judge(commandFrom(1, 10), 0.2).kind, RejectionKind::kStaleCommandId);
  EXPECT_EQ(arbiter.judge(commandFrom(1, 9), 0.2).verdict, V::kRejected);
  const auto unknown = arbiter.judge(commandFrom(1, 11, ExamMode::kSweep, true), 0.2);
  EXPECT_EQ(unknown.verdict, V::kRejected);
  EXPECT_EQ(unknown.kind, RejectionKind::kUnknownHeartbeat);
  EXPECT_EQ(arbiter.judge(commandFrom(1, 12), 0.3).verdict, V::kCommand);
  // Another commander while the owner is heard: only a stop with takeover gets through.
  const auto refused = arbiter.judge(commandFrom(2, 100), 0.4);
  EXPECT_EQ(refused.verdict, V::kRejected);
  EXPECT_NE(refused.reason.find("owner 1 holds the controller"), std::string::npos);
  EXPECT_EQ(refused.kind, RejectionKind::kOwnedByAnother);
  EXPECT_EQ(arbiter.judge(commandFrom(2, 101, ExamMode::kHold), 0.4).verdict, V::kRejected);
  EXPECT_EQ(arbiter.judge(commandFrom(2, 102, ExamMode::kHold, false, true), 0.45).verdict,
            V::kCommand);
  EXPECT_EQ(arbiter.owner(0.5), 2);
  // The old owner's heartbeat is now refused, not taken as a command.
  const auto stale = arbiter.judge(commandFrom(1, 12, ExamMode::kSweep, true), 0.5);
  EXPECT_EQ(stale.verdict, V::kRejected);
  EXPECT_NE(stale.reason.find("owner 2 holds it"), std::string::npos);
  EXPECT_EQ(stale.kind, RejectionKind::kOwnedByAnother);
  // An owner silent beyond the timeout (robot time) lapses: anyone may claim.
  EXPECT_EQ(arbiter.owner(0.951), 0);
  EXPECT_EQ(arbiter.judge(commandFrom(3, 1), 1.0).verdict, V::kCommand);
  EXPECT_EQ(arbiter.owner(1.0), 3);
}

}  // namespace
}  // namespace robdvt
