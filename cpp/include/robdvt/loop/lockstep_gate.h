// Lockstep (robdvt_controller --lockstep): a --fast loop whose robot time waits for the processes
// the exam needs answers from, so that an exam runs as fast as the CPUs allow and sees every
// answer no later, in robot time, than a quiet real-time run would. Between ticks, never inside
// one, the loop does not run the tick at robot time t while
//   ultrasound  a US frame is due (the sensor thread renders it from the first tick at or after
//               its due time t_k) and t > t_k + segmenter_lag while it is not yet published, or,
//               with a segmenter taking part, not yet answered by it;
//   commander   the controller's owner takes part and t > its newest acknowledged robot time +
//               commander_lag (it has handled every state up to the time it acknowledged).
// While no commander takes part (before a workflow's first command, after it left), robot time
// runs no faster than the wall clock: a controller waiting for its workflow to start (seg serve
// loading its model, say) then costs what it costs in real time, not a core spinning in HOLD.
// Participants take part from their first LOCKSTEP_ACK (lockstep_ack_t) until they send one with
// `leaving` set, or until the loop has waited participant_timeout of wall clock for one of them
// in vain: then that participant is dropped (named on stderr, counted), and the loop runs on.
// A dead segmenter therefore costs the exam a named failure (its workflow watches seg serve;
// without answers the compression cannot go on) and a dead or hung commander the robot-time
// watchdog's commander_silent, never a hang. An ack after a drop makes a participant take part
// again.
//
// Threads: the sensor thread calls noteUsFrameDue / noteUsFramePublished, the LCM bridge the
// ack calls, the loop holds(); all lock-free. Times: robot time in s; timeouts in s of wall
// clock.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <limits>

#include "robdvt/loop/fast_pacing_gate.h"

namespace robdvt {

struct LockstepParams {
  double commander_lag = 0.020;     // s of robot time the loop runs ahead of the commander's ack
  double segmenter_lag = 0.025;     // s of robot time after a US frame's acquisition by which it
                                    // is answered (below one frame period)
  double participant_timeout = 5.0; // s of wall clock the loop waits for a silent participant
};

struct LockstepCounters {
  std::int64_t waits = 0;              // times the loop began to wait
  std::int64_t ultrasound_drops = 0;   // the sensor thread's frames no longer waited for
  double wait_wall_s = 0.0;            // wall clock spent waiting, s
  std::int64_t commander_drops = 0;    // the commander dropped after participant_timeout
  std::int64_t segmenter_drops = 0;    // the segmenter dropped after participant_timeout
  std::int64_t commander_acks = 0;
  std::int64_t segmenter_acks = 0;
};

class LockstepGate final : public FastPacingGate {
 public:
  // `period`: the control period, s (a frame due at t_k is acquired by the first tick ≥ t_k).
  LockstepGate(const LockstepParams& params, double period);

  // Sensor thread: the next US frame, `index`, will be acquired at the first tick at or after
  // robot time `due`; and frame `index`, acquired at robot time `acquired`, was published.
  void noteUsFrameDue(std::int64_t index, double due);
  void noteUsFramePublished(std::int64_t index, double acquired);
  // Bridge thread: the owner has handled every state up to robot time `robot_time`.
  void noteCommanderAck(double robot_time);
  // Bridge thread: the segmenter has answered every US frame up to `frame_index`.
  void noteSegmenterAck(std::int64_t frame_index);
  void noteCommanderLeaving();
  void noteSegmenterLeaving();

  bool holds(double robot_time) const override;

  const LockstepParams& params() const { return params_; }
  // Consistent once the loop has stopped; approximate while it runs.
  LockstepCounters counters() const;

 private:
  using Clock = std::chrono::steady_clock;
  struct Participant {
    std::atomic<bool> present{false};
    std::atomic<Clock::rep> heard_at{0};  // wall clock of its newest ack
    // The loop's bookkeeping (loop thread only): since when it has waited for this one.
    bool waiting = false;
    Clock::time_point wait_start{};
  };

  // True while the loop must wait for `who` (`needed`); drops it after participant_timeout of
  // wall clock without an ack during one wait.
  bool waitFor(Participant& who, bool needed, const char* name,
               std::atomic<std::int64_t>& drops) const;
  static void heard(Participant& who);

  // The sensor thread's frames (it alone writes them), read by the loop under a sequence lock.
  struct Frames {
    std::int64_t due_index = -1;
    double due_time = std::numeric_limits<double>::infinity();
    std::int64_t published_index = -1;
    double published_time = -std::numeric_limits<double>::infinity();
  };
  template <typename Change>
  void writeFrames(Change change);
  Frames readFrames() const;

  LockstepParams params_;
  double period_;
  std::atomic<std::uint64_t> frames_sequence_{0};  // odd while the sensor thread writes
  std::atomic<std::int64_t> due_index_{-1};
  std::atomic<double> due_time_{std::numeric_limits<double>::infinity()};
  std::atomic<std::int64_t> published_index_{-1};
  std::atomic<double> published_time_{-std::numeric_limits<double>::infinity()};
  std::atomic<std::int64_t> answered_index_{-1};
  std::atomic<double> commander_acked_{-std::numeric_limits<double>::infinity()};
  mutable Participant ultrasound_;  // the sensor thread, once it has a frame due
  mutable Participant commander_;
  mutable Participant segmenter_;
  mutable std::atomic<std::int64_t> ultrasound_drops_{0};
  mutable std::atomic<std::int64_t> commander_drops_{0};
  mutable std::atomic<std::int64_t> segmenter_drops_{0};
  std::atomic<std::int64_t> commander_acks_{0};
  std::atomic<std::int64_t> segmenter_acks_{0};
  // Real-time pacing while no commander takes part: robot and wall time when that began.
  mutable bool unattended_ = false;
  mutable double unattended_robot_ = 0.0;
  mutable Clock::time_point unattended_wall_{};
  mutable bool holding_ = false;
  mutable Clock::time_point hold_start_{};
  mutable std::atomic<std::int64_t> waits_{0};
  mutable std::atomic<double> wait_wall_s_{0.0};
};

}  // namespace robdvt
