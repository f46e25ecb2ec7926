#include "robdvt/lcm/lcm_bridge.h"

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include <lcm/lcm-cpp.hpp>

#include "robdvt/core/realtime_thread.h"
#include "robdvt/lcm/lcm_decode.h"
#include "robdvt/lcm/path_model_lcm.h"
#include "robdvt/path/path_model_validation.h"
#include "robdvt/robot/panda_limits.h"
#include "robdvt_lcm/controller_status_t.hpp"
#include "robdvt_lcm/exam_command_t.hpp"
#include "robdvt_lcm/lockstep_ack_t.hpp"
#include "robdvt_lcm/path_offset_t.hpp"
#include "robdvt_lcm/pedal_t.hpp"
#include "robdvt_lcm/phantom_truth_t.hpp"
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

// A limit or value in a rejection reason: shortest form ("2", "0.03", "1.5e-05").
std::string number(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", value);
  return text;
}

std::int64_t toMicroseconds(double seconds) { return static_cast<std::int64_t>(std::llround(seconds * 1e6)); }

template <int N>
void copyTo(double (&out)[N], const Eigen::Matrix<double, N, 1>& in) {
  for (int i = 0; i < N; ++i) out[i] = in[i];
}

}  // namespace

namespace {

// The command in a decoded message, or the reason it is invalid (naming the field).
std::variant<ExamCommand, std::string> validatedCommand(const robdvt_lcm::exam_command_t& message,
                                                        const ControllerConfig& limits) {
  if (message.owner_id == 0) {
    return std::string("field 'owner_id': must be a non-zero commander id");
  }
  ExamCommand command;
  command.owner_id = message.owner_id;
  command.command_id = message.command_id;
  command.utime = message.utime;
  command.heartbeat = message.heartbeat;
  command.takeover = message.takeover;
  if (message.heartbeat) return command;  // no command fields to check or use

  const std::optional<ExamMode> mode = parseExamMode(message.mode);
  if (!mode) {
    return "field 'mode': unknown mode '" + message.mode +
           "' (expected HOLD, MOVE, LAND, SWEEP, INTERACT, RETRACT or TARE)";
  }
  if (*mode == ExamMode::kFault) {
    return "field 'mode': FAULT cannot be commanded (HOLD, MOVE, LAND, SWEEP, INTERACT, RETRACT, TARE)";
  }
  const double scalars[] = {message.max_speed, message.f_d, message.v_s, message.s_start,
                            message.s_end, message.controller_gain};
  if (!allFinite(scalars, 6) || !allFinite(message.target_position, 3) ||
      !allFinite(message.target_orientation, 4)) {
    return std::string("a numeric field is NaN or infinite");
  }
  command.mode = *mode;
  command.max_speed = message.max_speed;
  command.f_d = message.f_d;
  command.v_s = message.v_s;
  command.s_start = message.s_start;
  command.s_end = message.s_end;
  command.detent = message.detent != 0;
  if (message.takeover && *mode != ExamMode::kHold && *mode != ExamMode::kRetract) {
    return "field 'takeover': only a HOLD or RETRACT may take over, not " + message.mode;
  }
  if (!message.controller.empty()) {
    const std::optional<ForceControllerType> controller = parseForceController(message.controller);
    if (!controller) {
      std::string known;
      for (ForceControllerType type : kForceControllerTypes) {
        known += (known.empty() ? "" : ", ") + std::string(forceControllerName(type));
      }
      return "field 'controller': unknown controller '" + message.controller + "' (expected " +
             known + ")";
    }
    if (message.controller_gain < 0.0 || message.controller_gain > 0.1) {
      return std::string("field 'controller_gain': expected 0 (default) to 0.1 m/s per N");
    }
    command.sets_controller = true;
    command.controller = *controller;
    command.controller_gain = message.controller_gain;
  }
  const SafetyParams& safety = limits.safety;
  if (*mode == ExamMode::kLand || *mode == ExamMode::kSweep) {
    // Below f_high the contact filter of Eq. 4 keeps α < 1, the approach speed keeps pushing and
    // the force limit-cycles about f_low (measured: ±1.6 N at 2 Hz for f_d = 1.5 N).
    const double min_f_d = limits.contact_filter.f_high;
    if (!(message.f_d >= min_f_d && message.f_d < safety.max_contact_force)) {
      return "field 'f_d': expected a contact force in [" + number(min_f_d) +
             " (contact_filter.f_high), " + number(safety.max_contact_force) +
             " (safety.max_contact_force)) N, got " + number(message.f_d);
    }
    if (message.s_start < 0.0 || message.s_start > 1.0 || message.s_end < 0.0 ||
        message.s_end > 1.0) {
      return std::string("fields 's_start'/'s_end': expected normalised arc length in [0, 1]");
    }
  }
  if (*mode == ExamMode::kInteract) {
    const VirtualFixtureParams& fixture = limits.interact.fixture;
    if (!(message.f_d >= fixture.f_min && message.f_d <= fixture.f_max)) {
      return "field 'f_d': expected the virtual fixture's starting force in [" +
             number(fixture.f_min) + ", " + number(fixture.f_max) + "] N, got " +
             number(message.f_d);
    }
    if (message.s_start < 0.0 || message.s_start > 1.0) {
      return std::string("field 's_start': expected normalised arc length in [0, 1]");
    }
  }
  if (*mode == ExamMode::kSweep && !(message.v_s > 0.0 && message.v_s <= safety.max_scan_speed)) {
    return "field 'v_s': expected a scan speed in (0, " + number(safety.max_scan_speed) +
           " (safety.max_scan_speed)] m/s, got " + number(message.v_s);
  }
  if (*mode == ExamMode::kMove) {
    const double* q = message.target_orientation;
    const Eigen::Quaterniond orientation(q[0], q[1], q[2], q[3]);
    if (std::abs(orientation.norm() - 1.0) > kUnitQuaternionTolerance) {
      return "field 'target_orientation': expected a unit quaternion (w, x, y, z), norm is " +
             number(orientation.norm());
    }
    const Eigen::Vector3d position(message.target_position[0], message.target_position[1],
                                   message.target_position[2]);
    if ((position - Eigen::Vector3d(0.0, 0.0, kShoulderHeight)).norm() > kPandaReach) {
      return "field 'target_position': out of the Panda's reach (" +
             number((position - Eigen::Vector3d(0.0, 0.0, kShoulderHeight)).norm()) +
             " m from the shoulder, reach 0.855 m)";
    }
    if (message.max_speed < 0.0) return std::string("field 'max_speed': must be ≥ 0 m/s");
    command.target.position = position;
    command.target.orientation = orientation.normalized();
  }
  return command;
}

}  // namespace

std::variant<ExamCommand, CommandRejection> decodeExamCommand(const void* data, int size,
                                                              const ControllerConfig& limits) {
  constexpr const char* kType = "robdvt_lcm.exam_command_t";
  const std::size_t bytes = size < 0 ? 0 : static_cast<std::size_t>(size);
  // The layout of lcmtypes/exam_command_t.lcm up to its last variable-length field.
  EncodedReader reader(data, bytes);
  if (!reader.skip(8 + 8 + 8 + 8 + 1 + 1)) return CommandRejection{RejectionKind::kMalformed, reader.truncated(kType)};
  for (const char* field : {"mode", "controller"}) {
    if (auto problem = reader.string(kType, field)) {
      return CommandRejection{RejectionKind::kMalformed, *problem};
    }
  }
  robdvt_lcm::exam_command_t message;
  if (auto problem = decodeLcmMessage(data, bytes, message, kType)) {
    return CommandRejection{RejectionKind::kMalformed, *problem};
  }
  auto command = validatedCommand(message, limits);
  if (auto* reason = std::get_if<std::string>(&command)) {
    return CommandRejection{RejectionKind::kInvalidField, *reason, message.owner_id,
                            message.command_id, message.heartbeat != 0};
  }
  return std::get<ExamCommand>(command);
}

std::variant<PathOffsetMessage, std::string> decodePathOffset(const void* data, std::size_t size,
                                                              const ControllerConfig& limits) {
  robdvt_lcm::path_offset_t message;
  if (auto problem = decodeLcmMessage(data, size, message, "robdvt_lcm.path_offset_t")) {
    return *problem;
  }
  if (!std::isfinite(message.lateral) || !std::isfinite(message.depth)) {
    return std::string("fields 'lateral'/'depth': NaN or infinite");
  }
  const double total = std::hypot(message.lateral, message.depth);
  const double max_total = limits.path_offset.max_total;
  if (total > max_total) {
    return "fields 'lateral'/'depth': an offset of " + number(total) + " m, beyond " +
           number(max_total) + " m (path_offset.max_total)";
  }
  if (message.clears < 0) {
    return "field 'clears': expected the controller's path_offset_clears (≥ 0), got " +
           std::to_string(message.clears);
  }
  PathOffsetMessage decoded;
  decoded.owner_id = message.owner_id;
  decoded.request.lateral = message.lateral;
  decoded.request.depth = message.depth;
  decoded.request.clears = message.clears;
  return decoded;
}

LcmBridge::LcmBridge(ControlLoop& loop, const ControllerConfig& config, const std::string& url,
                     const std::string& urdf_path, const SessionKey& session_key,
                     double max_publish_rate, LockstepGate* lockstep)
    : loop_(loop),
      config_(config),
      planning_model_(urdf_path),
      samples_(loop.attachOutput()),
      lcm_(std::make_unique<lcm::LCM>(url)),
      arbiter_(config.safety.commander_timeout),
      authenticator_(session_key) {
  lockstep_ = lockstep;
  if (!lcm_->good()) {
    throw std::runtime_error("LCM: cannot open provider '" + (url.empty() ? "default" : url) +
                             "' (is there a multicast route? see README)");
  }
  if (max_publish_rate > 0.0) {
    min_publish_interval_ = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
        std::chrono::duration<double>(1.0 / max_publish_rate));
  }
  lcm_->subscribe(kExamCommandChannel, &LcmBridge::onMessage, this);
  lcm_->subscribe(kPathModelChannel, &LcmBridge::onMessage, this);
  lcm_->subscribe(kPedalChannel, &LcmBridge::onMessage, this);
  lcm_->subscribe(kPathOffsetChannel, &LcmBridge::onMessage, this);
  if (lockstep_ != nullptr) lcm_->subscribe(kLockstepAckChannel, &LcmBridge::onMessage, this);
}

LcmBridge::~LcmBridge() { stop(); }

void LcmBridge::start() {
  running_ = true;
  thread_ = std::thread([this] { run(); });
}

std::string LcmBridge::raiseThreadPriority(int priority) {
  return setThreadFifo(thread_, priority);
}

void LcmBridge::stop() {
  if (!running_.exchange(false)) return;
  if (thread_.joinable()) thread_.join();
}

void LcmBridge::publishQueued() {
  while (samples_.tryPop(newest_)) {
    latest_q_ = newest_.state.q;
    publishPhantomTruth(newest_);
    const auto now = std::chrono::steady_clock::now();
    if (now - last_publish_ < min_publish_interval_) {
      if (newest_pending_) ++skipped_samples_;  // the one it replaces is never published
      newest_pending_ = true;
      continue;
    }
    last_publish_ = now;
    publish(newest_);
    newest_pending_ = false;
  }
  const auto now = std::chrono::steady_clock::now();
  if (newest_pending_ && now - last_publish_ >= min_publish_interval_) {
    last_publish_ = now;
    publish(newest_);
    newest_pending_ = false;
  }
}

void LcmBridge::run() {
  while (true) {
    const bool keep_running = running_.load();
    publishQueued();
    if (!keep_running) break;
    lcm_->handleTimeout(1);
  }
}

void LcmBridge::report(const std::string& channel, const std::string& reason) {
  if (reported_rejections_++ < kReportedRejectionsMax) {
    std::fprintf(stderr, "robdvt_controller: dropped %s message: %s\n", channel.c_str(),
                 reason.c_str());
  }
}

void LcmBridge::onMessage(const lcm::ReceiveBuffer* buffer, const std::string& channel) {
  handleMessage(channel, buffer->data, buffer->data_size);
}

void LcmBridge::handleMessage(const std::string& channel, const void* data, std::size_t size) {
  if (channel == kExamCommandChannel || channel == kPathModelChannel || channel == kPedalChannel ||
      channel == kPathOffsetChannel) {
    const MessageAuthenticator::Result auth = authenticator_.check(channel, data, size);
    if (auth.kind != RejectionKind::kNone) {
      rejectUnauthenticated(channel, data, size, auth);
      return;
    }
  }
  if (channel == kExamCommandChannel) {
    onExamCommand(data, size);
  } else if (channel == kPathModelChannel) {
    onPathModel(data, size);
  } else if (channel == kPedalChannel) {
    onPedal(data, size);
  } else if (channel == kPathOffsetChannel) {
    onPathOffset(data, size);
  } else if (channel == kLockstepAckChannel && lockstep_ != nullptr) {
    onLockstepAck(data, size);
  }
}

void LcmBridge::onLockstepAck(const void* data, std::size_t size) {
  constexpr const char* kType = "robdvt_lcm.lockstep_ack_t";
  EncodedReader reader(data, size);
  robdvt_lcm::lockstep_ack_t ack;
  std::optional<std::string> problem;
  if (!reader.skip(8 + 8)) {
    problem = reader.truncated(kType);
  } else if (!(problem = reader.string(kType, "participant"))) {
    problem = decodeLcmMessage(data, size, ack, kType);
  }
  if (!problem && ack.participant == "commander") {
    if (ack.owner_id == 0 || ack.owner_id != arbiter_.owner(loop_.robotTime())) {
      ++dropped_lockstep_acks_;  // only the owner's answers pace the loop (no report: routine)
      return;
    }
    if (ack.leaving) {
      lockstep_->noteCommanderLeaving();
    } else {
      lockstep_->noteCommanderAck(static_cast<double>(ack.utime) * 1e-6);
    }
    return;
  }
  if (!problem && ack.participant == "segmenter") {
    if (ack.leaving) {
      lockstep_->noteSegmenterLeaving();
    } else {
      lockstep_->noteSegmenterAck(ack.frame_index);
    }
    return;
  }
  ++dropped_lockstep_acks_;
  report(kLockstepAckChannel, problem ? *problem
                                      : "field 'participant': expected 'commander' or 'segmenter', got '" +
                                            ack.participant + "'");
}

void NamedRejection::record(const CommandRejection& rejection) {
  if (rejection.heartbeat && rejection.owner_id == owner_id && rejection.command_id <= command_id) {
    return;
  }
  owner_id = rejection.owner_id;
  command_id = rejection.command_id;
  kind = rejection.kind;
  reason = rejection.reason;
}

void LcmBridge::rejectCommand(const CommandRejection& rejection) {
  ++dropped_commands_;
  command_rejection_.record(rejection);
  report(kExamCommandChannel, rejection.reason);
}

void LcmBridge::rejectUnauthenticated(const std::string& channel, const void* data,
                                      std::size_t size, const MessageAuthenticator::Result& result) {
  auth_rejections_.record(channel, result);
  if (channel == kPathOffsetChannel) {
    rejectPathOffset(result.reason);
    return;
  }
  if (channel != kExamCommandChannel) {
    ++(channel == kPedalChannel ? dropped_pedal_ : rejected_paths_);
    report(channel, result.reason);
    return;
  }
  // Named under the owner and command it claims, so that the commander it names learns that
  // somebody without the key speaks in its name (the bytes are decoded only for that).
  robdvt_lcm::exam_command_t claimed{};
  const bool decoded = !decodeLcmMessage(data, size, claimed, "robdvt_lcm.exam_command_t");
  rejectCommand({result.kind, result.reason, decoded ? claimed.owner_id : 0,
                 decoded ? claimed.command_id : 0, decoded && claimed.heartbeat != 0});
}

void LcmBridge::onExamCommand(const void* data, std::size_t size) {
  const int bytes = size > static_cast<std::size_t>(INT_MAX) ? -1 : static_cast<int>(size);
  auto decoded = decodeExamCommand(data, bytes, config_);
  if (auto* rejection = std::get_if<CommandRejection>(&decoded)) {
    rejectCommand(*rejection);
    return;
  }
  const ExamCommand& command = std::get<ExamCommand>(decoded);
  const double now = loop_.robotTime();
  const CommandArbiter::Decision decision = arbiter_.judge(command, now);
  if (decision.verdict == CommandArbiter::Verdict::kRejected) {
    rejectCommand({decision.kind, decision.reason, command.owner_id, command.command_id,
                   command.heartbeat});
    return;
  }
  if (decision.verdict == CommandArbiter::Verdict::kCommand) {
    if (!loop_.inbox().tryPush(command)) {
      rejectCommand({RejectionKind::kInboxFull, "command inbox full", command.owner_id,
                     command.command_id, false});
      return;
    }
    ++accepted_commands_;
  }
  loop_.noteCommander(true, arbiter_.lastHeard());
}

void LcmBridge::onPedal(const void* data, std::size_t size) {
  robdvt_lcm::pedal_t message;
  if (auto problem = decodeLcmMessage(data, size, message, "robdvt_lcm.pedal_t")) {
    ++dropped_pedal_;
    report(kPedalChannel, *problem);
    return;
  }
  ++pedal_messages_;
  loop_.notePedal(message.pressed, loop_.robotTime());
}

void LcmBridge::rejectPathOffset(const std::string& reason) {
  ++dropped_path_offsets_;
  path_offset_rejection_ = reason;
  report(kPathOffsetChannel, reason);
}

void LcmBridge::onPathOffset(const void* data, std::size_t size) {
  auto decoded = decodePathOffset(data, size, config_);
  if (auto* reason = std::get_if<std::string>(&decoded)) {
    rejectPathOffset(*reason);
    return;
  }
  const PathOffsetMessage& message = std::get<PathOffsetMessage>(decoded);
  const std::int64_t owner = arbiter_.owner(loop_.robotTime());
  if (owner == 0 || message.owner_id != owner) {
    rejectPathOffset("field 'owner_id': " + std::to_string(message.owner_id) +
                     " is not the controller's owner (" +
                     (owner == 0 ? std::string("none") : std::to_string(owner)) + ")");
    return;
  }
  if (!loop_.pathOffsetInbox().tryPush(message.request)) {
    rejectPathOffset("path offset inbox full");
    return;
  }
  ++accepted_path_offsets_;
}

void LcmBridge::onPathModel(const void* data, std::size_t size) {
  PathModelData model_data;
  std::optional<std::string> reason = decodePathModelMessage(data, size, model_data);
  if (!reason) reason = validatePathModel(model_data, config_.safety.workspace);
  if (!reason) {
    try {
      auto plan = planPathReachability(planning_model_, PathModel(model_data), latest_q_,
                                       config_.reachability);
      if (auto* problem = std::get_if<std::string>(&plan)) {
        reason = *problem;
      } else if (loop_.pathInbox().tryPush(std::get<PathPlan>(plan))) {
        ++accepted_paths_;
        return;
      } else {
        reason = "path inbox full";
      }
    } catch (const std::exception& error) {
      reason = error.what();
    }
  }
  ++rejected_paths_;
  rejected_path_id_ = model_data.id;
  path_rejection_ = *reason;
  report(kPathModelChannel, "path model " + std::to_string(model_data.id) + " rejected: " + *reason);
}

void LcmBridge::publishPhantomTruth(const TickSample& sample) {
  const SimulationTruth& truth = sample.truth;
  const Pose& pose = truth.phantom_pose;
  if (!pose.position.allFinite() || !pose.orientation.coeffs().allFinite()) return;  // hardware
  const bool moved = pose.position != phantom_truth_.position ||
                     pose.orientation.coeffs() != phantom_truth_.orientation.coeffs();
  const double period = moved ? kPhantomTruthMovingPeriod : kPhantomTruthStillPeriod;
  const double t = sample.state.time;
  constexpr double kTickSlack = 1e-7;  // s: robot times are sums of the period
  if (phantom_truth_time_ >= 0.0 && t - phantom_truth_time_ < period - kTickSlack) return;
  robdvt_lcm::phantom_truth_t message;
  message.utime = toMicroseconds(t);
  copyTo(message.position, Eigen::Vector3d(pose.position));
  message.orientation[0] = pose.orientation.w();
  message.orientation[1] = pose.orientation.x();
  message.orientation[2] = pose.orientation.y();
  message.orientation[3] = pose.orientation.z();
  copyTo(message.twist, truth.phantom_twist);
  lcm_->publish(kPhantomTruthChannel, &message);
  phantom_truth_ = pose;
  phantom_truth_time_ = t;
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

  const ControllerStatus& c = sample.status;
  robdvt_lcm::controller_status_t status;
  status.utime = state.utime;
  status.tick = sample.tick;
  status.mode = examModeName(c.mode);
  status.phase = modePhaseName(c.phase);
  status.controller = forceControllerName(c.controller);
  status.owner_id = arbiter_.owner(sample.state.time);
  status.last_command_id = c.last_command_id;
  status.motion_done = c.motion_done;
  status.path_model_id = sample.path_model_id;
  status.probe_flipped = c.probe_flipped;
  status.scan_speed_limit = std::min(c.scan_speed_limit, config_.safety.max_scan_speed);
  status.s = c.s;
  status.f_d = c.f_d;
  status.f = c.f;
  status.e_f = c.e_f;
  status.alpha = c.alpha;
  status.v_f = c.v_f;
  for (int k = 0; k < 3; ++k) {
    status.position_error[k] = c.pose_error[k];
    status.orientation_error[k] = c.pose_error[3 + k];
  }
  status.probe_speed = c.probe_speed;
  status.joint_limit_distance = c.joint_limit_distance;
  status.tick_compute_us = sample.tick_compute_us;
  status.tick_compute_p99_us = sample.tick_compute_p99_us;
  status.late_ticks = sample.late_ticks;
  status.worst_lateness_us = sample.worst_lateness_us;
  status.dropped_commands = dropped_commands_.load();
  status.rejected_owner_id = command_rejection_.owner_id;
  status.rejected_command_id = command_rejection_.command_id;
  status.command_rejection = command_rejection_.reason;
  status.command_rejection_kind = static_cast<std::int32_t>(command_rejection_.kind);
  status.rejected_paths = rejected_paths_.load();
  status.rejected_path_id = rejected_path_id_;
  status.path_rejection = path_rejection_;
  status.safety_clamps = sample.safety_clamps;
  status.fault_flags = c.fault_flags;
  status.pedal_pressed = c.pedal_pressed;
  copyTo(status.interaction_force, Eigen::Vector3d(c.interaction_force));
  status.dropped_pedal_messages = dropped_pedal_.load();
  status.lockstep = lockstep_ != nullptr;
  const AuthRejections::Summary auth = auth_rejections_.summary();
  status.unauthenticated_messages = auth.unauthenticated;
  status.replayed_messages = auth.replayed;
  status.auth_rejection_kind = static_cast<std::int32_t>(auth.kind);
  status.auth_rejection = auth.reason;
  status.path_offset[0] = c.path_offset.x();
  status.path_offset[1] = c.path_offset.y();
  status.path_offset_clears = c.path_offset_clears;
  status.stale_path_offsets = c.stale_path_offsets;
  status.dropped_path_offsets = dropped_path_offsets_.load();
  status.path_offset_rejection = path_offset_rejection_;
  lcm_->publish(kControllerStatusChannel, &status);
  ++published_samples_;
}

}  // namespace robdvt
