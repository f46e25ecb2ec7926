#include "robdvt/lcm/lcm_bridge.h"

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include <lcm/lcm-cpp.hpp>

#include "robdvt_lcm/controller_status_t.hpp"
#include "robdvt_lcm/exam_command_t.hpp"
#include "robdvt_lcm/robot_state_t.hpp"
#include "robdvt/path/path_model_lcm.h"
#include "robdvt/path/path_model_validation.h"

namespace robdvt {
namespace {

constexpr double kUnitQuaternionTolerance = 1e-3;
constexpr double kPandaReach = 0.855;          // m, from the shoulder (joint 2 axis)
constexpr double kShoulderHeight = 0.333;      // m above panda_link0
constexpr std::int64_t kReportedRejectionsMax = 20;

bool allFinite(const double* values, int n) {
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(values[i])) return false;
  }
  return true;
}

std::int64_t toMicroseconds(double seconds) { return static_cast<std::int64_t>(std::llround(seconds * 1e6)); }

template <int N>
void copyTo(double (&out)[N], const Eigen::Matrix<double, N, 1>& in) {
  for (int i = 0; i < N; ++i) out[i] = in[i];
}

}  // namespace

std::variant<ExamCommand, std::string> decodeExamCommand(const void* data, int size,
                                                         const ControllerConfig& limits) {
  robdvt_lcm::exam_command_t message;
  if (size <= 0 || message.decode(data, 0, size) != size) {
    return "not a valid robdvt_lcm.exam_command_t (" + std::to_string(size) +
           " bytes; fingerprint or length mismatch)";
  }
  const std::optional<ExamMode> mode = parseExamMode(message.mode);
  if (!mode) {
    return "field 'mode': unknown mode '" + message.mode +
           "' (expected HOLD, MOVE, LAND, SWEEP, INTERACT or RETRACT)";
  }
  if (*mode == ExamMode::kInteract || *mode == ExamMode::kFault) {
    return "field 'mode': " + message.mode +
           " is not available in this controller yet (HOLD, MOVE, LAND, SWEEP, RETRACT)";
  }
  const double scalars[] = {message.max_speed, message.f_d, message.v_s, message.s_start,
                            message.s_end};
  if (!allFinite(scalars, 5) || !allFinite(message.target_position, 3) ||
      !allFinite(message.target_orientation, 4)) {
    return std::string("a numeric field is NaN or infinite");
  }
  ExamCommand command;
  command.command_id = message.command_id;
  command.utime = message.utime;
  command.mode = *mode;
  command.max_speed = message.max_speed;
  command.f_d = message.f_d;
  command.v_s = message.v_s;
  command.s_start = message.s_start;
  command.s_end = message.s_end;
  if (!message.controller.empty()) {
    const std::optional<ForceControllerType> controller = parseForceController(message.controller);
    if (!controller) {
      return "field 'controller': unknown controller '" + message.controller +
             "' (expected proposed, constrained, impedance or fundamental)";
    }
    if (message.controller_gain < 0.0 || message.controller_gain > 0.1) {
      return std::string("field 'controller_gain': expected 0 (default) to 0.1 m/s per N");
    }
    command.sets_controller = true;
    command.controller = *controller;
    command.controller_gain = message.controller_gain;
  }
  if (*mode == ExamMode::kLand || *mode == ExamMode::kSweep) {
    if (!(message.f_d >= 0.5 && message.f_d < limits.max_contact_force)) {
      return "field 'f_d': expected a contact force in [0.5, " +
             std::to_string(limits.max_contact_force) + ") N, got " + std::to_string(message.f_d);
    }
    if (message.s_start < 0.0 || message.s_start > 1.0 || message.s_end < 0.0 ||
        message.s_end > 1.0) {
      return std::string("fields 's_start'/'s_end': expected normalised arc length in [0, 1]");
    }
  }
  if (*mode == ExamMode::kSweep && !(message.v_s > 0.0 && message.v_s <= limits.max_scan_speed)) {
    return "field 'v_s': expected a scan speed in (0, " + std::to_string(limits.max_scan_speed) +
           "] m/s (the automatic scan speed limit), got " + std::to_string(message.v_s);
  }
  if (*mode == ExamMode::kMove) {
    const double* q = message.target_orientation;
    const Eigen::Quaterniond orientation(q[0], q[1], q[2], q[3]);
    if (std::abs(orientation.norm() - 1.0) > kUnitQuaternionTolerance) {
      return "field 'target_orientation': expected a unit quaternion (w, x, y, z), norm is " +
             std::to_string(orientation.norm());
    }
    const Eigen::Vector3d position(message.target_position[0], message.target_position[1],
                                   message.target_position[2]);
    if ((position - Eigen::Vector3d(0.0, 0.0, kShoulderHeight)).norm() > kPandaReach) {
      return "field 'target_position': out of the Panda's reach (" +
             std::to_string((position - Eigen::Vector3d(0.0, 0.0, kShoulderHeight)).norm()) +
             " m from the shoulder, reach 0.855 m)";
    }
    if (message.max_speed < 0.0) return std::string("field 'max_speed': must be ≥ 0 m/s");
    command.target.position = position;
    command.target.orientation = orientation.normalized();
  }
  return command;
}

LcmBridge::LcmBridge(ControlLoop& loop, const ControllerConfig& config, const std::string& url,
                     double max_publish_rate)
    : loop_(loop),
      config_(config),
      samples_(loop.attachOutput()),
      lcm_(std::make_unique<lcm::LCM>(url)) {
  if (!lcm_->good()) {
    throw std::runtime_error("LCM: cannot open provider '" + (url.empty() ? "default" : url) +
                             "' (is there a multicast route? see README)");
  }
  if (max_publish_rate > 0.0) {
    min_publish_interval_ = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
        std::chrono::duration<double>(1.0 / max_publish_rate));
  }
  lcm_->subscribe(kExamCommandChannel, &LcmBridge::onExamCommand, this);
  lcm_->subscribe(kPathModelChannel, &LcmBridge::onPathModel, this);
}

LcmBridge::~LcmBridge() { stop(); }

void LcmBridge::start() {
  running_ = true;
  thread_ = std::thread([this] { run(); });
}

void LcmBridge::stop() {
  if (!running_.exchange(false)) return;
  if (thread_.joinable()) thread_.join();
}

void LcmBridge::run() {
  TickSample sample;
  while (true) {
    const bool keep_running = running_.load();
    while (samples_.tryPop(sample)) {
      const auto now = std::chrono::steady_clock::now();
      if (now - last_publish_ < min_publish_interval_) {
        ++skipped_samples_;
        continue;
      }
      last_publish_ = now;
      publish(sample);
    }
    if (!keep_running) break;
    lcm_->handleTimeout(1);
    const double silence =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - commander_last_heard_).count();
    loop_.setCommanderSilent(commander_heard_ && silence > config_.commander_timeout);
  }
}

void LcmBridge::report(const std::string& channel, const std::string& reason) {
  if (reported_rejections_++ < kReportedRejectionsMax) {
    std::fprintf(stderr, "robdvt_controller: dropped %s message: %s\n", channel.c_str(),
                 reason.c_str());
  }
}

void LcmBridge::onExamCommand(const lcm::ReceiveBuffer* buffer, const std::string& channel) {
  auto decoded = decodeExamCommand(buffer->data, static_cast<int>(buffer->data_size), config_);
  if (auto* reason = std::get_if<std::string>(&decoded)) {
    ++dropped_commands_;
    report(channel, *reason);
    return;
  }
  const ExamCommand& command = std::get<ExamCommand>(decoded);
  commander_heard_ = true;
  commander_last_heard_ = std::chrono::steady_clock::now();
  if (command.command_id == last_command_id_) return;  // heartbeat
  if (!loop_.inbox().tryPush(command)) {
    ++dropped_commands_;
    report(channel, "command inbox full");
    return;
  }
  last_command_id_ = command.command_id;
  ++accepted_commands_;
}

void LcmBridge::onPathModel(const lcm::ReceiveBuffer* buffer, const std::string& channel) {
  PathModelData data;
  std::optional<std::string> reason =
      decodePathModelMessage(buffer->data, buffer->data_size, data);
  if (!reason) reason = validatePathModel(data, config_.workspace);
  if (!reason) {
    try {
      if (loop_.pathInbox().tryPush(PathModel(data))) {
        ++accepted_paths_;
        return;
      }
      reason = "path inbox full";
    } catch (const std::exception& error) {
      reason = error.what();
    }
  }
  ++rejected_paths_;
  report(channel, "path model rejected: " + *reason);
}

void LcmBridge::publish(const TickSample& sample) {
  robdvt_lcm::robot_state_t state;
  state.utime = toMicroseconds(sample.state.time);
  state.tick = sample.tick;
  copyTo(state.q, sample.state.q);
  copyTo(state.dq, sample.state.dq);
  copyTo(state.tau_J, sample.state.tau_J);
  copyTo(state.tau_ext, sample.state.tau_ext_hat);
  copyTo(state.position, Eigen::Vector3d(sample.pose.position));
  const Eigen::Quaterniond& q = sample.pose.orientation;
  state.orientation[0] = q.w();
  state.orientation[1] = q.x();
  state.orientation[2] = q.y();
  state.orientation[3] = q.z();
  copyTo(state.twist, sample.twist);
  copyTo(state.ft_wrench, sample.state.ft_wrench_S);
  copyTo(state.ext_wrench, sample.state.O_F_ext_hat_K);
  lcm_->publish(kRobotStateChannel, &state);

  robdvt_lcm::controller_status_t status;
  status.utime = state.utime;
  status.tick = sample.tick;
  status.mode = examModeName(sample.status.mode);
  status.controller = forceControllerName(sample.status.controller);
  status.last_command_id = sample.status.last_command_id;
  status.motion_done = sample.status.motion_done;
  status.path_model_id = sample.path_model_id;
  status.s = sample.status.s;
  status.f_d = sample.status.f_d;
  status.f = sample.status.f;
  status.e_f = sample.status.e_f;
  status.alpha = sample.status.alpha;
  status.v_f = sample.status.v_f;
  for (int k = 0; k < 3; ++k) {
    status.position_error[k] = sample.status.pose_error[k];
    status.orientation_error[k] = sample.status.pose_error[3 + k];
  }
  status.tick_compute_us = sample.tick_compute_us;
  status.tick_compute_p99_us = sample.tick_compute_p99_us;
  status.late_ticks = sample.late_ticks;
  status.dropped_commands = dropped_commands_.load();
  status.safety_clamps = sample.safety_clamps;
  status.fault_flags = sample.status.fault_flags;
  lcm_->publish(kControllerStatusChannel, &status);
  ++published_samples_;
}

}  // namespace robdvt
