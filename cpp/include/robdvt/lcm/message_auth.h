// Authentication of the messages that move the robot (docs/safety.md "Command authentication"):
// EXAM_COMMAND, PATH_MODEL, PATH_OFFSET, PEDAL and SIM_OPERATOR_WRENCH carry, as their last three
// fields,
//   int64_t auth_sender;    random per sending process, non-zero
//   int64_t auth_counter;   strictly increasing per sender (every channel), from 1
//   int8_t  auth_mac[32];   HMAC-SHA256(session key, channel || 0x00 || encoding[0 : n − 32])
// so that the trailer is the encoding's last 48 bytes whatever the type, and the MAC covers
// everything before itself: the type's fingerprint, every field, the sender and the counter, and
// the channel it was sent on. The key is the session's: 32 random bytes that the process which
// starts the controller writes to a file only its user can read (readSessionKeyFile) and hands
// to its commanders. HMAC-SHA256 is OpenSSL's (libcrypto).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <string>
#include <variant>
#include <vector>

#include "robdvt/loop/command_rejection.h"

namespace robdvt {

inline constexpr std::size_t kSessionKeyBytes = 32;
inline constexpr std::size_t kMacBytes = 32;
inline constexpr std::size_t kAuthTrailerBytes = 8 + 8 + kMacBytes;  // sender, counter, MAC
// Out-of-order messages of one sender on one channel accepted below its newest counter (UDP may
// reorder); anything older, or seen, is a replay (the sliding window of RFC 4303 §3.4.3).
inline constexpr std::int64_t kReplayWindow = 64;
// Senders (per channel) a controller remembers; a session has a handful (workflow, heartbeat
// keeper, clinician, viewer). One more is refused rather than forgetting one (which would let
// its old messages be replayed).
inline constexpr std::size_t kMaxAuthSenders = 64;

using SessionKey = std::array<std::uint8_t, kSessionKeyBytes>;
using Mac = std::array<std::uint8_t, kMacBytes>;

// HMAC-SHA256 (RFC 2104 with FIPS 180-4 SHA-256) of `data` under `key`, by OpenSSL.
Mac hmacSha256(const std::uint8_t* key, std::size_t key_size, const void* data, std::size_t size);

// The MAC an authenticated message of `size` bytes on `channel` must end with.
Mac messageMac(const SessionKey& key, const std::string& channel, const void* data,
               std::size_t size);

// Writes sender, counter and MAC into the trailer of an encoded message (its auth fields
// zero-filled or not). False if `size` cannot hold the type's fingerprint and a trailer.
bool signMessage(const SessionKey& key, const std::string& channel, std::int64_t sender,
                 std::int64_t counter, std::uint8_t* encoded, std::size_t size);

// The key in `path`: 64 hexadecimal digits (one newline may follow), in a regular file owned by
// this user that neither group nor others may read or write. Otherwise why not, naming the file.
std::variant<SessionKey, std::string> readSessionKeyFile(const std::string& path);

// The path of the key file: `option` (--session-key) if given, else $ROBDVT_SESSION_KEY, else "".
std::string sessionKeyPath(const std::string& option);

// A process's signing identity: a random sender id and its counter (not thread-safe: one per
// publishing thread, or a lock around sign-and-publish).
class MessageSigner {
 public:
  explicit MessageSigner(const SessionKey& key);
  // Signs `encoded` (an encoding of one of the authenticated types) for `channel`.
  void sign(const std::string& channel, std::vector<std::uint8_t>& encoded);
  // The encoding of `message` (an LCM type with the auth fields last), signed for `channel`.
  template <typename Message>
  std::vector<std::uint8_t> encodeSigned(const std::string& channel, const Message& message) {
    std::vector<std::uint8_t> bytes(static_cast<std::size_t>(message.getEncodedSize()));
    message.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
    sign(channel, bytes);
    return bytes;
  }
  std::int64_t sender() const { return sender_; }

 private:
  SessionKey key_;
  std::int64_t sender_;
  std::int64_t counter_ = 0;
};

// The receiving side: checks the MAC, then the sender's counter on that channel.
class MessageAuthenticator {
 public:
  struct Result {
    RejectionKind kind = RejectionKind::kNone;  // kNone: authentic; kUnauthenticated, kReplayed
    std::string reason;                          // names the field; empty when authentic
  };

  explicit MessageAuthenticator(const SessionKey& key);
  // Never throws. Allocates only for a reason and for a sender it has not seen before (not in
  // the real-time tick: the LCM threads call it).
  Result check(const std::string& channel, const void* data, std::size_t size);

 private:
  struct SenderWindow {
    std::string channel;
    std::int64_t sender = 0;
    std::int64_t newest = 0;   // the highest counter accepted
    std::uint64_t seen = 0;    // bit d: counter newest − d accepted
  };

  SessionKey key_;
  std::vector<SenderWindow> senders_;
};

// The authentication failures of a controller's receivers (the LCM bridge's thread and the
// simulated hand's), counted and the newest named, for CONTROLLER_STATUS. Thread-safe.
class AuthRejections {
 public:
  struct Summary {
    std::int64_t unauthenticated = 0;
    std::int64_t replayed = 0;
    RejectionKind kind = RejectionKind::kNone;  // of the newest
    std::string reason;                         // the newest, "CHANNEL: reason"
  };

  void record(const std::string& channel, const MessageAuthenticator::Result& result);
  Summary summary() const;

 private:
  mutable std::mutex mutex_;
  Summary summary_;
};

}  // namespace robdvt
