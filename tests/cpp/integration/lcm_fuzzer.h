// Fuzzing helpers for the input channels' tests: LCM encoding to bytes, and a seeded source of
// random and mutated messages (bytes flipped, an int32 length or count set to an extreme, cut or
// padded) from valid templates; the tests' session key and a signer with it.
#pragma once

#include <algorithm>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "robdvt/lcm/message_auth.h"

namespace robdvt::testing {

using Bytes = std::vector<std::uint8_t>;

inline constexpr SessionKey kTestSessionKey = {
    0x52, 0x6f, 0x62, 0x64, 0x76, 0x74, 0x20, 0x74, 0x65, 0x73, 0x74, 0x20, 0x6b, 0x65, 0x79, 0x21,
    0x0f, 0x1e, 0x2d, 0x3c, 0x4b, 0x5a, 0x69, 0x78, 0x87, 0x96, 0xa5, 0xb4, 0xc3, 0xd2, 0xe1, 0xf0};

// One commander's signing: `bytes` (mutated or not) signed for `channel` with the next counter,
// as a process with the session key sends them (too short for a trailer: left as they are).
class TestSigner {
 public:
  Bytes operator()(const std::string& channel, Bytes bytes) {
    signer_.sign(channel, bytes);
    return bytes;
  }

 private:
  MessageSigner signer_{kTestSessionKey};
};

template <typename Message>
Bytes encode(const Message& message) {
  Bytes bytes(message.getEncodedSize());
  message.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  return bytes;
}

// Random bytes, or a valid message with bytes flipped, length fields overwritten, cut or padded.
class Fuzzer {
 public:
  explicit Fuzzer(const std::vector<Bytes>& templates) : templates_(templates), rng_(20261216) {}

  Bytes next() {
    const int kind = pick(10);
    if (kind < 3) {  // noise
      Bytes noise(pick(600));
      for (auto& b : noise) b = static_cast<std::uint8_t>(rng_());
      return noise;
    }
    Bytes bytes = templates_[pick(static_cast<int>(templates_.size()))];
    if (bytes.empty()) return bytes;
    switch (kind) {
      case 3:
      case 4:
      case 5:
        for (int flips = 1 + pick(8); flips > 0; --flips) {
          bytes[pick(static_cast<int>(bytes.size()))] ^= static_cast<std::uint8_t>(1 + pick(255));
        }
        break;
      case 6:
      case 7: {  // an int32 anywhere (string lengths, counts) set to an extreme
        const std::uint32_t values[] = {0u, 0xFFFFFFFFu, 0x7FFFFFFFu, 0x80000000u, 1u, 4096u};
        const std::size_t at = pick(static_cast<int>(bytes.size()));
        for (int i = 0; i < 4 && at + i < bytes.size(); ++i) {
          bytes[at + i] = static_cast<std::uint8_t>(values[pick(6)] >> (24 - 8 * i));
        }
        break;
      }
      case 8:
        bytes.resize(pick(static_cast<int>(bytes.size())));
        break;
      default:
        for (int extra = 1 + pick(64); extra > 0; --extra) bytes.push_back(static_cast<std::uint8_t>(rng_()));
    }
    return bytes;
  }
  int pick(int n) { return static_cast<int>(rng_() % static_cast<unsigned>(std::max(n, 1))); }

 private:
  std::vector<Bytes> templates_;
  std::mt19937 rng_;
};

}  // namespace robdvt::testing
