#include "robdvt/lcm/message_auth.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <random>
#include <sstream>

#include <openssl/core_names.h>
#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <openssl/params.h>

namespace robdvt {
namespace {

constexpr std::size_t kFingerprintBytes = 8;
constexpr const char* kSessionKeyEnv = "ROBDVT_SESSION_KEY";

struct MacDeleter {
  void operator()(EVP_MAC* mac) const { EVP_MAC_free(mac); }
  void operator()(EVP_MAC_CTX* context) const { EVP_MAC_CTX_free(context); }
};

// HMAC-SHA256 over the concatenation of `parts` (pointer, size).
Mac hmacOver(const std::uint8_t* key, std::size_t key_size,
             std::initializer_list<std::pair<const void*, std::size_t>> parts) {
  Mac out{};
  // Fetched once (a fetch looks the algorithm up under a lock); an EVP_MAC is shared by threads.
  static const std::unique_ptr<EVP_MAC, MacDeleter> mac(EVP_MAC_fetch(nullptr, "HMAC", nullptr));
  std::unique_ptr<EVP_MAC_CTX, MacDeleter> context(mac ? EVP_MAC_CTX_new(mac.get()) : nullptr);
  char digest[] = "SHA256";
  const OSSL_PARAM params[] = {
      OSSL_PARAM_construct_utf8_string(OSSL_MAC_PARAM_DIGEST, digest, 0), OSSL_PARAM_construct_end()};
  std::size_t length = 0;
  bool ok = context && EVP_MAC_init(context.get(), key, key_size, params) == 1;
  for (const auto& [data, size] : parts) {
    ok = ok && EVP_MAC_update(context.get(), static_cast<const unsigned char*>(data), size) == 1;
  }
  ok = ok && EVP_MAC_final(context.get(), out.data(), &length, out.size()) == 1;
  if (!ok || length != out.size()) out.fill(0);  // matches no key's MAC of anything (2^-256)
  return out;
}

std::int64_t readBigEndian(const std::uint8_t* bytes) {
  std::uint64_t value = 0;
  for (int i = 0; i < 8; ++i) value = (value << 8) | bytes[i];
  return static_cast<std::int64_t>(value);
}

void writeBigEndian(std::int64_t value, std::uint8_t* bytes) {
  const auto bits = static_cast<std::uint64_t>(value);
  for (int i = 0; i < 8; ++i) bytes[i] = static_cast<std::uint8_t>(bits >> (56 - 8 * i));
}

int hexDigit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

}  // namespace

Mac hmacSha256(const std::uint8_t* key, std::size_t key_size, const void* data, std::size_t size) {
  return hmacOver(key, key_size, {{data, size}});
}

Mac messageMac(const SessionKey& key, const std::string& channel, const void* data,
               std::size_t size) {
  const std::size_t covered = size >= kMacBytes ? size - kMacBytes : 0;
  const char separator = '\0';
  return hmacOver(key.data(), key.size(),
                  {{channel.data(), channel.size()}, {&separator, 1}, {data, covered}});
}

bool signMessage(const SessionKey& key, const std::string& channel, std::int64_t sender,
                 std::int64_t counter, std::uint8_t* encoded, std::size_t size) {
  if (size < kFingerprintBytes + kAuthTrailerBytes) return false;
  std::uint8_t* trailer = encoded + size - kAuthTrailerBytes;
  writeBigEndian(sender, trailer);
  writeBigEndian(counter, trailer + 8);
  const Mac mac = messageMac(key, channel, encoded, size);
  std::memcpy(trailer + 16, mac.data(), mac.size());
  return true;
}

std::variant<SessionKey, std::string> readSessionKeyFile(const std::string& path) {
  const std::string named = "session key file '" + path + "'";
  struct stat info {};
  if (::stat(path.c_str(), &info) != 0) return named + ": " + std::strerror(errno);
  if (!S_ISREG(info.st_mode)) return named + ": not a regular file";
  if (info.st_uid != ::geteuid()) return named + ": owned by another user";
  if ((info.st_mode & 077) != 0) {
    char mode[8];
    std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(info.st_mode & 07777));
    return named + ": mode " + mode + " lets others read or write it (expected 0600)";
  }
  std::ifstream file(path);
  std::stringstream text;
  text << file.rdbuf();
  std::string hex = text.str();
  if (!hex.empty() && hex.back() == '\n') hex.pop_back();
  SessionKey key{};
  bool valid = hex.size() == 2 * kSessionKeyBytes;
  for (std::size_t i = 0; valid && i < kSessionKeyBytes; ++i) {
    const int high = hexDigit(hex[2 * i]), low = hexDigit(hex[2 * i + 1]);
    valid = high >= 0 && low >= 0;
    key[i] = static_cast<std::uint8_t>(high * 16 + low);
  }
  if (!valid) return named + ": expected 64 hexadecimal digits (`robdvt session-key FILE` writes one)";
  return key;
}

std::string sessionKeyPath(const std::string& option) {
  if (!option.empty()) return option;
  const char* from_environment = std::getenv(kSessionKeyEnv);
  return from_environment != nullptr ? from_environment : "";
}

MessageSigner::MessageSigner(const SessionKey& key) : key_(key) {
  std::random_device random;
  do {
    sender_ = static_cast<std::int64_t>(((static_cast<std::uint64_t>(random()) << 32) | random()) >> 1);
  } while (sender_ == 0);
}

void MessageSigner::sign(const std::string& channel, std::vector<std::uint8_t>& encoded) {
  signMessage(key_, channel, sender_, ++counter_, encoded.data(), encoded.size());
}

MessageAuthenticator::MessageAuthenticator(const SessionKey& key) : key_(key) {
  senders_.reserve(kMaxAuthSenders);
}

MessageAuthenticator::Result MessageAuthenticator::check(const std::string& channel,
                                                         const void* data, std::size_t size) {
  if (data == nullptr || size < kFingerprintBytes + kAuthTrailerBytes) {
    return {RejectionKind::kUnauthenticated, "too short to carry auth_sender, auth_counter, auth_mac (" +
                                           std::to_string(size) + " bytes)"};
  }
  const auto* bytes = static_cast<const std::uint8_t*>(data);
  const std::uint8_t* trailer = bytes + size - kAuthTrailerBytes;
  const Mac expected = messageMac(key_, channel, data, size);
  if (CRYPTO_memcmp(expected.data(), trailer + 16, kMacBytes) != 0) {
    return {RejectionKind::kUnauthenticated,
            "field 'auth_mac': not this session's HMAC-SHA256 of the message (no or another key, "
            "or the message was altered)"};
  }
  const std::int64_t sender = readBigEndian(trailer);
  const std::int64_t counter = readBigEndian(trailer + 8);
  if (sender == 0 || counter <= 0) {
    return {RejectionKind::kUnauthenticated, "fields 'auth_sender'/'auth_counter': must be non-zero/positive"};
  }
  SenderWindow* window = nullptr;
  for (SenderWindow& known : senders_) {
    if (known.sender == sender && known.channel == channel) window = &known;
  }
  if (window == nullptr) {
    if (senders_.size() >= kMaxAuthSenders) {
      return {RejectionKind::kUnauthenticated, "more than " + std::to_string(kMaxAuthSenders) +
                                             " senders on this controller's channels"};
    }
    senders_.push_back({channel, sender, counter, 1});
    return {RejectionKind::kNone, {}};
  }
  if (counter > window->newest) {
    const std::int64_t ahead = counter - window->newest;
    window->seen = ahead >= kReplayWindow ? 0 : window->seen << ahead;
    window->seen |= 1;
    window->newest = counter;
    return {RejectionKind::kNone, {}};
  }
  const std::int64_t behind = window->newest - counter;
  if (behind >= kReplayWindow || (window->seen >> behind) & 1U) {
    return {RejectionKind::kReplayed, "field 'auth_counter': " + std::to_string(counter) +
                                    (behind >= kReplayWindow ? " is too old" : " was used already") +
                                    " (sender " + std::to_string(sender) + "'s newest is " +
                                    std::to_string(window->newest) + ")"};
  }
  window->seen |= std::uint64_t{1} << behind;
  return {RejectionKind::kNone, {}};
}

void AuthRejections::record(const std::string& channel, const MessageAuthenticator::Result& result) {
  const std::lock_guard<std::mutex> lock(mutex_);
  if (result.kind == RejectionKind::kReplayed) {
    ++summary_.replayed;
  } else {
    ++summary_.unauthenticated;
  }
  summary_.kind = result.kind;
  summary_.reason = channel + ": " + result.reason;
}

AuthRejections::Summary AuthRejections::summary() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return summary_;
}

}  // namespace robdvt
