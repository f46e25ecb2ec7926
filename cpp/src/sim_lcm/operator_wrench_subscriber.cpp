#include "robdvt/sim_lcm/operator_wrench_subscriber.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include <lcm/lcm-cpp.hpp>

#include "robdvt/lcm/channels.h"
#include "robdvt/lcm/lcm_decode.h"
#include "robdvt_lcm/wrench_t.hpp"

namespace robdvt {
namespace {

constexpr std::int64_t kReportedDropsMax = 20;

}  // namespace

OperatorWrenchSubscriber::OperatorWrenchSubscriber(HandWrenchInput& input, const ControlLoop& loop,
                                                   const std::string& url,
                                                   const SessionKey& session_key,
                                                   AuthRejections& rejections)
    : input_(input),
      loop_(loop),
      authenticator_(session_key),
      rejections_(rejections),
      lcm_(std::make_unique<lcm::LCM>(url)) {
  if (!lcm_->good()) {
    throw std::runtime_error("LCM: cannot open provider '" + (url.empty() ? "default" : url) +
                             "' for " + kSimOperatorWrenchChannel);
  }
  lcm_->subscribe(kSimOperatorWrenchChannel, &OperatorWrenchSubscriber::onMessage, this);
}

OperatorWrenchSubscriber::~OperatorWrenchSubscriber() { stop(); }

void OperatorWrenchSubscriber::start() {
  running_ = true;
  thread_ = std::thread([this] { run(); });
}

void OperatorWrenchSubscriber::stop() {
  if (!running_.exchange(false)) return;
  if (thread_.joinable()) thread_.join();
}

void OperatorWrenchSubscriber::run() {
  while (running_.load()) lcm_->handleTimeout(10);
}

void OperatorWrenchSubscriber::onMessage(const lcm::ReceiveBuffer* buffer, const std::string&) {
  handleMessage(buffer->data, buffer->data_size);
}

std::optional<std::string> OperatorWrenchSubscriber::handleMessage(const void* data,
                                                                   std::size_t size) {
  const MessageAuthenticator::Result auth = authenticator_.check(kSimOperatorWrenchChannel, data, size);
  if (auth.kind != RejectionKind::kNone) rejections_.record(kSimOperatorWrenchChannel, auth);
  robdvt_lcm::wrench_t message{};
  std::optional<std::string> problem =
      auth.kind != RejectionKind::kNone
          ? auth.reason
          : decodeLcmMessage(data, size, message, "robdvt_lcm.wrench_t");
  const Eigen::Vector3d force(message.force[0], message.force[1], message.force[2]);
  const Eigen::Vector3d torque(message.torque[0], message.torque[1], message.torque[2]);
  if (!problem) {
    if (!force.allFinite() || !torque.allFinite() || !std::isfinite(message.hold)) {
      problem = "a numeric field is NaN or infinite";
    } else if (force.norm() > kMaxForce) {
      problem = "field 'force': |force| " + std::to_string(force.norm()) + " N above " +
                std::to_string(kMaxForce) + " N";
    } else if (torque.norm() > kMaxTorque) {
      problem = "field 'torque': |torque| " + std::to_string(torque.norm()) + " N·m above " +
                std::to_string(kMaxTorque) + " N·m";
    } else if (!(message.hold >= 0.0 && message.hold <= kMaxHold)) {
      problem = "field 'hold': expected 0 to " + std::to_string(kMaxHold) + " s, got " +
                std::to_string(message.hold);
    }
  }
  if (problem) {
    if (dropped_++ < kReportedDropsMax) {
      std::fprintf(stderr, "robdvt_controller: dropped %s message: %s\n", kSimOperatorWrenchChannel,
                   problem->c_str());
    }
    return problem;
  }
  Vector6d wrench;
  wrench << force, torque;
  const double stamped = std::min(static_cast<double>(message.utime) * 1e-6, loop_.robotTime());
  if (!input_.post(wrench, stamped + message.hold, message.hold == 0.0)) {
    ++dropped_;
    return std::string("hand wrench queue full");
  }
  ++received_;
  return std::nullopt;
}

}  // namespace robdvt
