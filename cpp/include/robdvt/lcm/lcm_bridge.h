// The LCM side of the controller, on its own thread: publishes every tick's ROBOT_STATE and
// CONTROLLER_STATUS from the loop's output queue, and turns received messages into inputs of the
// loop. EXAM_COMMAND, PATH_MODEL, PATH_OFFSET and PEDAL must carry this session's MAC and a fresh counter
// (lcm/message_auth.h; otherwise dropped, counted and named: kUnauthenticated, kReplayed).
// Every input is decoded by code that cannot throw (lcm_decode.h), validated, and then:
//   EXAM_COMMAND  judged by the CommandArbiter (one owner at a time, increasing ids, heartbeats
//                 that cannot be taken for commands); commands go to the loop's inbox, and the
//                 owner's every message stamps the robot-time watchdog (ControlLoop::noteCommander).
//   PATH_MODEL    checked for reachability by this robot (planPathReachability, from the newest
//                 configuration) and handed to the loop as a PathPlan.
//   PATH_OFFSET   the owner's path offset (the ultrasound servo): finite and within
//                 path_offset.max_total, from the controller's owner (the arbiter's), into the
//                 loop's path-offset inbox (the controller's limiter then bounds its rate).
//   PEDAL         the foot pedal: every message stamps the loop's pedal with the robot time now
//                 (ControlLoop::notePedal; silent for virtual_fixture.pedal_timeout = released).
//   LOCKSTEP_ACK  with a LockstepGate only (--lockstep): the owner's and the segmenter's acks
//                 (loop/lockstep_gate.h); another commander's ack is ignored (counted).
// A malformed, invalid or refused message is dropped, counted, reported on stderr (rate-limited)
// and named in CONTROLLER_STATUS (command_rejection, path_rejection); nothing here can block or
// crash the tick.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <variant>

#include "robdvt/lcm/channels.h"
#include "robdvt/lcm/message_auth.h"
#include "robdvt/loop/command_arbiter.h"
#include "robdvt/loop/command_rejection.h"
#include "robdvt/loop/control_loop.h"
#include "robdvt/loop/controller_config.h"
#include "robdvt/robot/panda_limits.h"

namespace lcm {
class LCM;
class ReceiveBuffer;
}  // namespace lcm

namespace robdvt {

// Why an EXAM_COMMAND was dropped, and whose it was (0 when the bytes did not decode).
struct CommandRejection {
  RejectionKind kind = RejectionKind::kMalformed;
  std::string reason;  // names the field
  std::int64_t owner_id = 0;
  std::int64_t command_id = 0;
  bool heartbeat = false;  // the refused message was a heartbeat, not a command
};

// The command rejection CONTROLLER_STATUS names: the newest, except that a refused heartbeat of
// the named commander for the named command or an earlier one keeps the named reason. A client's
// heartbeat can cross the status that tells it its command was refused (and its heartbeat
// keeper's can lag its newest command), and the command's reason is the one it waits for.
struct NamedRejection {
  std::int64_t owner_id = 0;
  std::int64_t command_id = 0;
  RejectionKind kind = RejectionKind::kNone;
  std::string reason;

  void record(const CommandRejection& rejection);
};

// Decodes one EXAM_COMMAND payload and validates it against what this controller can do and the
// configured safety limits. Returns the command (or heartbeat), or why it was rejected. Never
// throws, whatever the bytes.
std::variant<ExamCommand, CommandRejection> decodeExamCommand(const void* data, int size,
                                                              const ControllerConfig& limits);

// Decodes one PATH_OFFSET payload and validates it (finite, within limits.path_offset.max_total);
// the request and the owner it claims, or why it was rejected (naming the field). Never throws.
struct PathOffsetMessage {
  std::int64_t owner_id = 0;
  PathOffsetRequest request;
};
std::variant<PathOffsetMessage, std::string> decodePathOffset(const void* data, std::size_t size,
                                                              const ControllerConfig& limits);

class LcmBridge {
 public:
  // `url`: an LCM provider URL; empty = LCM's default (LCM_DEFAULT_URL or udpm multicast).
  // `urdf_path`: the robot model for the reachability check of path models.
  // `session_key`: the key every command must be signed with (readSessionKeyFile).
  // `max_publish_rate`: 0 publishes every tick (--realtime: 1 kHz); > 0 caps ROBOT_STATE and
  // CONTROLLER_STATUS at that many per wall-clock second, skipping ticks in between (--fast runs
  // 20–40× real time, and 60k datagrams/s would drown every receiver's socket buffer). The newest
  // tick is always published within one interval, even when the loop pauses (a --fast loop in
  // lockstep with a simulated clinician waits for the answer to the state it last published).
  // The trace still records every tick.
  // `lockstep`: the gate of a --lockstep loop (nullptr: none; it must outlive the bridge).
  LcmBridge(ControlLoop& loop, const ControllerConfig& config, const std::string& url,
            const std::string& urdf_path, const SessionKey& session_key,
            double max_publish_rate = 0.0,
            LockstepGate* lockstep = nullptr);
  ~LcmBridge();

  void start();
  // After start(): SCHED_FIFO at `priority` for the bridge's thread; "" when granted, else why
  // not (robdvt/core/realtime_thread.h).
  std::string raiseThreadPriority(int priority);
  // Publishes what is still queued, then stops the thread.
  void stop();

  // One received message, as the LCM subscriptions deliver it, and one round of publishing what
  // the loop has queued. Public for tests and fuzzing without a network: call them from one
  // thread only (the bridge's own once start()ed, else the caller's).
  void handleMessage(const std::string& channel, const void* data, std::size_t size);
  void publishQueued();

  std::int64_t droppedCommands() const { return dropped_commands_.load(); }
  std::int64_t rejectedPaths() const { return rejected_paths_.load(); }
  std::int64_t acceptedPaths() const { return accepted_paths_.load(); }
  std::int64_t acceptedCommands() const { return accepted_commands_.load(); }
  std::int64_t publishedSamples() const { return published_samples_.load(); }
  std::int64_t skippedSamples() const { return skipped_samples_.load(); }
  std::int64_t droppedPedalMessages() const { return dropped_pedal_.load(); }
  std::int64_t pedalMessages() const { return pedal_messages_.load(); }
  std::int64_t droppedLockstepAcks() const { return dropped_lockstep_acks_.load(); }
  // PATH_OFFSET messages handed to the loop, and dropped (malformed, invalid, not the owner's,
  // unauthenticated, inbox full), the newest drop's reason (bridge thread only).
  std::int64_t acceptedPathOffsets() const { return accepted_path_offsets_.load(); }
  std::int64_t droppedPathOffsets() const { return dropped_path_offsets_.load(); }
  const std::string& pathOffsetRejection() const { return path_offset_rejection_; }
  // Every receiver's authentication failures (the simulated hand's subscriber records here too).
  AuthRejections& authRejections() { return auth_rejections_; }
  const AuthRejections& authRejections() const { return auth_rejections_; }

 private:
  void run();
  void publish(const TickSample& sample);
  // PHANTOM_TRUTH (simulated backends only: a finite SimulationTruth::phantom_pose), from every
  // sample: every kPhantomTruthMovingPeriod of robot time while the pose changes, every
  // kPhantomTruthStillPeriod while it holds.
  void publishPhantomTruth(const TickSample& sample);
  void onMessage(const lcm::ReceiveBuffer* buffer, const std::string& channel);
  void onExamCommand(const void* data, std::size_t size);
  void onPathModel(const void* data, std::size_t size);
  void onPedal(const void* data, std::size_t size);
  void onPathOffset(const void* data, std::size_t size);
  void rejectPathOffset(const std::string& reason);
  void onLockstepAck(const void* data, std::size_t size);
  void rejectCommand(const CommandRejection& rejection);
  void rejectUnauthenticated(const std::string& channel, const void* data, std::size_t size,
                             const MessageAuthenticator::Result& result);
  void report(const std::string& channel, const std::string& reason);

  ControlLoop& loop_;
  ControllerConfig config_;
  KdlModel planning_model_;  // the bridge thread's own (KDL solvers are not thread-safe)
  ControlLoop::SampleQueue& samples_;
  std::unique_ptr<lcm::LCM> lcm_;
  std::thread thread_;
  std::atomic<bool> running_{false};
  std::atomic<std::int64_t> dropped_commands_{0};
  std::atomic<std::int64_t> accepted_commands_{0};
  std::atomic<std::int64_t> published_samples_{0};
  std::atomic<std::int64_t> skipped_samples_{0};
  std::atomic<std::int64_t> rejected_paths_{0};
  std::atomic<std::int64_t> accepted_paths_{0};
  std::atomic<std::int64_t> dropped_pedal_{0};
  std::atomic<std::int64_t> pedal_messages_{0};
  std::atomic<std::int64_t> dropped_lockstep_acks_{0};  // malformed, or not from the owner
  std::atomic<std::int64_t> accepted_path_offsets_{0};
  std::atomic<std::int64_t> dropped_path_offsets_{0};
  std::string path_offset_rejection_;  // the newest dropped PATH_OFFSET's reason
  LockstepGate* lockstep_ = nullptr;
  std::chrono::steady_clock::duration min_publish_interval_{};
  std::chrono::steady_clock::time_point last_publish_;
  static constexpr double kPhantomTruthMovingPeriod = 0.01;  // s of robot time
  static constexpr double kPhantomTruthStillPeriod = 1.0;    // s of robot time
  Pose phantom_truth_;               // the pose PHANTOM_TRUTH last published ...
  double phantom_truth_time_ = -1.0; // ... at this robot time (s; < 0: none yet)
  TickSample newest_;            // the newest sample popped ...
  bool newest_pending_ = false;  // ... not yet published (skipped by the rate cap)
  CommandArbiter arbiter_;
  MessageAuthenticator authenticator_;
  AuthRejections auth_rejections_;
  // Configuration of the newest sample popped (before the first: the start configuration).
  Vector7d latest_q_ = toVector7d(kPandaReadyPose);
  // The rejections CONTROLLER_STATUS names.
  NamedRejection command_rejection_;
  std::int64_t rejected_path_id_ = -1;
  std::string path_rejection_;
  std::int64_t reported_rejections_ = 0;
};

}  // namespace robdvt
