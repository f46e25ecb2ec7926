#include "robdvt/lcm/lcm_bridge.h"

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include <lcm/lcm-cpp.hpp>

#include "robdvt_lcm/controller_status_t.hpp"
#include "robdvt_lcm/exam_command_t.hpp"
#include "robdvt_lcm/robot_state_t.hpp"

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
                                                         std::int64_t last_command_id) {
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
  if (*mode != ExamMode::kHold && *mode != ExamMode::kMove) {
    return "field 'mode': " + message.mode + " is not available in this controller yet (HOLD, MOVE)";
  }
  if (message.command_id == last_command_id) {
    return "field 'command_id': " + std::to_string(message.command_id) + " was already accepted";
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

LcmBridge::LcmBridge(ControlLoop& loop, const std::string& url)
    : loop_(loop), samples_(loop.attachOutput()), lcm_(std::make_unique<lcm::LCM>(url)) {
  if (!lcm_->good()) {
    throw std::runtime_error("LCM: cannot open provider '" + (url.empty() ? "default" : url) +
                             "' (is there a multicast route? see README)");
  }
  lcm_->subscribe(kExamCommandChannel, &LcmBridge::onExamCommand, this);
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
    while (samples_.tryPop(sample)) publish(sample);
    if (!keep_running) break;
    lcm_->handleTimeout(1);
  }
}

void LcmBridge::onExamCommand(const lcm::ReceiveBuffer* buffer, const std::string& channel) {
  auto decoded = decodeExamCommand(buffer->data, static_cast<int>(buffer->data_size),
                                   last_command_id_);
  if (auto* reason = std::get_if<std::string>(&decoded)) {
    ++dropped_commands_;
    if (reported_rejections_++ < kReportedRejectionsMax) {
      std::fprintf(stderr, "robdvt_controller: dropped %s message: %s\n", channel.c_str(),
                   reason->c_str());
    }
    return;
  }
  const ExamCommand& command = std::get<ExamCommand>(decoded);
  if (!loop_.inbox().tryPush(command)) {
    ++dropped_commands_;
    std::fprintf(stderr, "robdvt_controller: dropped %s message: command inbox full\n",
                 channel.c_str());
    return;
  }
  last_command_id_ = command.command_id;
  ++accepted_commands_;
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
  status.controller = sample.status.mode == ExamMode::kMove ? "cartesian_impedance"
                                                            : "joint_impedance";
  status.last_command_id = sample.status.last_command_id;
  status.motion_done = sample.status.motion_done;
  status.s = 0.0;
  status.f_d = 0.0;
  status.f = 0.0;
  status.e_f = 0.0;
  status.alpha = 0.0;
  status.v_f = 0.0;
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
