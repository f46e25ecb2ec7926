// Command authentication (lcm/message_auth.h): OpenSSL's HMAC-SHA256 against RFC 4231's known
// answers; a signed message is authentic once, its copy is a replay, a flipped byte anywhere (or
// another key, or another channel) makes it unauthenticated; the replay window; the key file.
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <variant>
#include <vector>

#include "robdvt/lcm/channels.h"
#include "robdvt/lcm/message_auth.h"
#include "robdvt_lcm/exam_command_t.hpp"

namespace robdvt {
namespace {

using Bytes = std::vector<std::uint8_t>;

std::string hex(const Mac& mac) {
  std::string out;
  char digits[3];
  for (std::uint8_t byte : mac) {
    std::snprintf(digits, sizeof digits, "%02x", byte);
    out += digits;
  }
  return out;
}

SessionKey keyOf(std::uint8_t first) {
  SessionKey key{};
  for (std::size_t i = 0; i < key.size(); ++i) key[i] = static_cast<std::uint8_t>(first + 7 * i);
  return key;
}

Bytes heartbeat(std::int64_t owner, std::int64_t command) {
  robdvt_lcm::exam_command_t message{};
  message.owner_id = owner;
  message.command_id = command;
  message.heartbeat = true;
  Bytes bytes(static_cast<std::size_t>(message.getEncodedSize()));
  message.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  return bytes;
}

Bytes signedWith(const SessionKey& key, std::int64_t sender, std::int64_t counter, Bytes bytes,
                 const std::string& channel = kExamCommandChannel) {
  EXPECT_TRUE(signMessage(key, channel, sender, counter, bytes.data(), bytes.size()));
  return bytes;
}

RejectionKind check(MessageAuthenticator& authenticator, const Bytes& bytes,
                    const std::string& channel = kExamCommandChannel) {
  return authenticator.check(channel, bytes.data(), bytes.size()).kind;
}

TEST(MessageAuth, HmacSha256GivesRfc4231KnownAnswers) {
  // RFC 4231 §4.2, test case 1: key 0x0b × 20, "Hi There".
  const Bytes key1(20, 0x0b);
  const std::string data1 = "Hi There";
  EXPECT_EQ(hex(hmacSha256(key1.data(), key1.size(), data1.data(), data1.size())),
            "b0344c61d8db38535ca8afceaf0bf12b881dc200c9833da726e9376c2e32cff7");
  // §4.3, test case 2: key "Jefe", "what do ya want for nothing?".
  const std::string key2 = "Jefe";
  const std::string data2 = "what do ya want for nothing?";
  EXPECT_EQ(hex(hmacSha256(reinterpret_cast<const std::uint8_t*>(key2.data()), key2.size(),
                           data2.data(), data2.size())),
            "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843");
  // §4.7, test case 6: a key longer than the block (131 × 0xaa) is hashed first.
  const Bytes key6(131, 0xaa);
  const std::string data6 = "Test Using Larger Than Block-Size Key - Hash Key First";
  EXPECT_EQ(hex(hmacSha256(key6.data(), key6.size(), data6.data(), data6.size())),
            "60e431591ee0b67f0d8a26aacbf5b77f8e0bc6213728c5140546040f0ee37f54");
}

TEST(MessageAuth, TheMacCoversTheChannelAndEverythingBeforeItself) {
  const SessionKey key = keyOf(3);
  const Bytes message = signedWith(key, 11, 1, heartbeat(5, 1));
  std::string covered = std::string(kExamCommandChannel) + '\0';
  covered.append(message.begin(), message.end() - kMacBytes);
  const Mac expected = hmacSha256(key.data(), key.size(), covered.data(), covered.size());
  EXPECT_EQ(Bytes(message.end() - kMacBytes, message.end()), Bytes(expected.begin(), expected.end()));
}

TEST(MessageAuth, ASignedMessageIsAuthenticOnceAndItsCopyIsAReplay) {
  const SessionKey key = keyOf(1);
  MessageAuthenticator authenticator(key);
  const Bytes first = signedWith(key, 77, 1, heartbeat(5, 3));
  EXPECT_EQ(check(authenticator, first), RejectionKind::kNone);
  const MessageAuthenticator::Result again =
      authenticator.check(kExamCommandChannel, first.data(), first.size());
  EXPECT_EQ(again.kind, RejectionKind::kReplayed);
  EXPECT_NE(again.reason.find("field 'auth_counter'"), std::string::npos) << again.reason;
  EXPECT_EQ(check(authenticator, signedWith(key, 77, 2, heartbeat(5, 3))), RejectionKind::kNone);
  // Another sender's counters are its own; the same sender's on another channel too.
  EXPECT_EQ(check(authenticator, signedWith(key, 78, 1, heartbeat(5, 3))), RejectionKind::kNone);
  EXPECT_EQ(check(authenticator, signedWith(key, 77, 1, heartbeat(5, 3), kPedalChannel), kPedalChannel),
            RejectionKind::kNone);
}

TEST(MessageAuth, AFlippedByteAnywhereAnotherKeyOrAnotherChannelIsUnauthenticated) {
  const SessionKey key = keyOf(1);
  MessageAuthenticator authenticator(key);
  const Bytes good = signedWith(key, 77, 1, heartbeat(5, 3));
  for (std::size_t at = 0; at < good.size(); ++at) {
    Bytes flipped = good;
    flipped[at] ^= 0x01;
    ASSERT_EQ(check(authenticator, flipped), RejectionKind::kUnauthenticated) << "byte " << at;
  }
  EXPECT_EQ(check(authenticator, signedWith(keyOf(2), 77, 1, heartbeat(5, 3))),
            RejectionKind::kUnauthenticated);
  EXPECT_EQ(check(authenticator, good, kPathModelChannel), RejectionKind::kUnauthenticated);
  EXPECT_EQ(check(authenticator, heartbeat(5, 3)), RejectionKind::kUnauthenticated);  // unsigned
  EXPECT_EQ(check(authenticator, Bytes{}), RejectionKind::kUnauthenticated);
  // None of those counted as the sender's: its message 1 is still fresh.
  EXPECT_EQ(check(authenticator, good), RejectionKind::kNone);
}

TEST(MessageAuth, ReorderedMessagesWithinTheWindowAreTakenOlderOrSeenOnesAreReplays) {
  const SessionKey key = keyOf(9);
  MessageAuthenticator authenticator(key);
  const auto send = [&](std::int64_t counter) {
    return check(authenticator, signedWith(key, 5, counter, heartbeat(5, counter)));
  };
  EXPECT_EQ(send(100), RejectionKind::kNone);
  EXPECT_EQ(send(98), RejectionKind::kNone);   // overtaken on the way: still fresh
  EXPECT_EQ(send(98), RejectionKind::kReplayed);
  EXPECT_EQ(send(100 - kReplayWindow + 1), RejectionKind::kNone);
  EXPECT_EQ(send(100 - kReplayWindow), RejectionKind::kReplayed);  // older than the window
  EXPECT_EQ(send(101 + kReplayWindow), RejectionKind::kNone);
  EXPECT_EQ(send(101), RejectionKind::kReplayed);
  EXPECT_EQ(send(0), RejectionKind::kUnauthenticated);  // counters start at 1
}

TEST(MessageAuth, MoreSendersThanTheTableHoldsAreRefusedNotForgotten) {
  const SessionKey key = keyOf(4);
  MessageAuthenticator authenticator(key);
  for (std::int64_t sender = 1; sender <= static_cast<std::int64_t>(kMaxAuthSenders); ++sender) {
    ASSERT_EQ(check(authenticator, signedWith(key, sender, 1, heartbeat(5, 1))), RejectionKind::kNone);
  }
  EXPECT_EQ(check(authenticator, signedWith(key, 1000, 1, heartbeat(5, 1))),
            RejectionKind::kUnauthenticated);
  EXPECT_EQ(check(authenticator, signedWith(key, 1, 1, heartbeat(5, 1))), RejectionKind::kReplayed);
}

TEST(MessageAuth, AKeyFileIsReadOnlyWhenPrivateAndWellFormed) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    ("robdvt_key_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "session.key").string();
  const auto write = [&](const std::string& text, mode_t mode) {
    { std::ofstream(path) << text; }
    ::chmod(path.c_str(), mode);
  };
  const std::string digits = "000102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d1e1f";
  write(digits + "\n", 0600);
  const auto key = readSessionKeyFile(path);
  ASSERT_TRUE(std::holds_alternative<SessionKey>(key)) << std::get<std::string>(key);
  EXPECT_EQ(std::get<SessionKey>(key)[31], 0x1f);
  write(digits, 0644);
  const auto readable = readSessionKeyFile(path);
  ASSERT_TRUE(std::holds_alternative<std::string>(readable));
  EXPECT_NE(std::get<std::string>(readable).find("mode 0644"), std::string::npos);
  EXPECT_NE(std::get<std::string>(readable).find(path), std::string::npos);
  write(digits.substr(2), 0600);
  ASSERT_TRUE(std::holds_alternative<std::string>(readSessionKeyFile(path)));
  write(digits.substr(0, 62) + "zz", 0600);
  ASSERT_TRUE(std::holds_alternative<std::string>(readSessionKeyFile(path)));
  EXPECT_TRUE(std::holds_alternative<std::string>(readSessionKeyFile((dir / "none").string())));
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace robdvt
