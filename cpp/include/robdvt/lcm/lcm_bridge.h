// The LCM side of the controller, on its own thread: publishes every tick's ROBOT_STATE and
// CONTROLLER_STATUS from the loop's output queue, hands validated EXAM_COMMANDs and PATH_MODELs
// to the loop's inboxes, and watches the exam workflow's heartbeat (any EXAM_COMMAND; a repeated
// command_id is only a heartbeat) on the wall clock. A malformed or invalid message is dropped,
// counted and reported (rate-limited on stderr); nothing here can block or crash the tick.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <variant>

#include "robdvt/loop/control_loop.h"
#include "robdvt/loop/controller_config.h"

namespace lcm {
class LCM;
class ReceiveBuffer;
}  // namespace lcm

namespace robdvt {

inline constexpr const char* kRobotStateChannel = "ROBOT_STATE";
inline constexpr const char* kControllerStatusChannel = "CONTROLLER_STATUS";
inline constexpr const char* kExamCommandChannel = "EXAM_COMMAND";

// Decodes one EXAM_COMMAND payload and validates it against what this controller can do and the
// configured safety limits. Returns the command, or the reason it was rejected (naming the
// field). Never throws.
std::variant<ExamCommand, std::string> decodeExamCommand(const void* data, int size,
                                                         const ControllerConfig& limits);

class LcmBridge {
 public:
  // `url`: an LCM provider URL; empty = LCM's default (LCM_DEFAULT_URL or udpm multicast).
  // `max_publish_rate`: 0 publishes every tick (--realtime: 1 kHz); > 0 caps ROBOT_STATE and
  // CONTROLLER_STATUS at that many per wall-clock second, skipping ticks in between (--fast runs
  // 20–40× real time, and 60k datagrams/s would drown every receiver's socket buffer). The trace
  // still records every tick.
  LcmBridge(ControlLoop& loop, const ControllerConfig& config, const std::string& url,
            double max_publish_rate = 0.0);
  ~LcmBridge();

  void start();
  // Publishes what is still queued, then stops the thread.
  void stop();

  std::int64_t droppedCommands() const { return dropped_commands_.load(); }
  std::int64_t rejectedPaths() const { return rejected_paths_.load(); }
  std::int64_t acceptedPaths() const { return accepted_paths_.load(); }
  std::int64_t acceptedCommands() const { return accepted_commands_.load(); }
  std::int64_t publishedSamples() const { return published_samples_.load(); }
  std::int64_t skippedSamples() const { return skipped_samples_.load(); }

 private:
  void run();
  void publish(const TickSample& sample);
  void onExamCommand(const lcm::ReceiveBuffer* buffer, const std::string& channel);
  void onPathModel(const lcm::ReceiveBuffer* buffer, const std::string& channel);
  void report(const std::string& channel, const std::string& reason);

  ControlLoop& loop_;
  ControllerConfig config_;
  ControlLoop::SampleQueue& samples_;
  std::unique_ptr<lcm::LCM> lcm_;
  std::thread thread_;
  std::atomic<bool> running_{false};
  std::atomic<std::int64_t> dropped_commands_{0};
  std::atomic<std::int64_t> accepted_commands_{0};
  std::atomic<std::int64_t> published_samples_{0};
  std::atomic<std::int64_t> skipped_samples_{0};
  std::chrono::steady_clock::duration min_publish_interval_{};
  std::chrono::steady_clock::time_point last_publish_;
  std::atomic<std::int64_t> rejected_paths_{0};
  std::atomic<std::int64_t> accepted_paths_{0};
  bool commander_heard_ = false;
  std::chrono::steady_clock::time_point commander_last_heard_;
  std::int64_t last_command_id_ = -1;
  std::int64_t reported_rejections_ = 0;
};

}  // namespace robdvt
