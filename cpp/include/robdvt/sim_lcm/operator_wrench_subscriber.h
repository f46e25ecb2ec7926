// The simulated clinician's hand over LCM: SIM_OPERATOR_WRENCH (wrench_t) received on a thread of
// its own and posted to the HandWrenchInput the simulated robot applies every step.
//
// Each message must carry this session's MAC and a fresh counter (lcm/message_auth.h; otherwise
// dropped and recorded in the AuthRejections CONTROLLER_STATUS names), and is decoded by code
// that cannot throw (lcm_decode.h) and checked: finite, |force|
// ≤ kMaxForce, |torque| ≤ kMaxTorque, hold in [0, kMaxHold]. A malformed or invalid message is
// dropped, counted and reported on stderr (rate-limited). A valid one applies until robot time
// min(utime, now) + hold (now: the loop's robot time, so a stamp from the future cannot make a
// wrench outlive its hold); hold 0 lets go.
//
// Units SI, frame B. Not real-time code (its own thread); it never blocks the tick.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include "robdvt/lcm/message_auth.h"
#include "robdvt/loop/control_loop.h"
#include "robdvt/sim/hand_wrench_input.h"

namespace lcm {
class LCM;
class ReceiveBuffer;
}  // namespace lcm

namespace robdvt {

class OperatorWrenchSubscriber {
 public:
  static constexpr double kMaxForce = 100.0;  // N, a firm hand
  static constexpr double kMaxTorque = 20.0;  // N·m
  static constexpr double kMaxHold = 1.0;     // s of robot time

  // `url`: LCM provider (empty: LCM's default). Throws std::runtime_error if LCM cannot open.
  // `session_key`: the key every wrench must be signed with; `rejections`: where an
  // unauthenticated or replayed one is recorded (LcmBridge::authRejections()).
  OperatorWrenchSubscriber(HandWrenchInput& input, const ControlLoop& loop, const std::string& url,
                           const SessionKey& session_key, AuthRejections& rejections);
  ~OperatorWrenchSubscriber();
  OperatorWrenchSubscriber(const OperatorWrenchSubscriber&) = delete;
  OperatorWrenchSubscriber& operator=(const OperatorWrenchSubscriber&) = delete;

  void start();
  void stop();  // idempotent

  // One received message, as the subscription delivers it. Public for tests without a network;
  // call it from one thread only (the subscriber's own once start()ed). Returns the problem if
  // the message was dropped.
  std::optional<std::string> handleMessage(const void* data, std::size_t size);

  std::int64_t received() const { return received_.load(); }
  std::int64_t dropped() const { return dropped_.load(); }

 private:
  void run();
  void onMessage(const lcm::ReceiveBuffer* buffer, const std::string& channel);

  HandWrenchInput& input_;
  const ControlLoop& loop_;
  MessageAuthenticator authenticator_;
  AuthRejections& rejections_;
  std::unique_ptr<lcm::LCM> lcm_;
  std::thread thread_;
  std::atomic<bool> running_{false};
  std::atomic<std::int64_t> received_{0};
  std::atomic<std::int64_t> dropped_{0};
};

}  // namespace robdvt
