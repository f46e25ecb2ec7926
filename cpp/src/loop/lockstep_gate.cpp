#include "robdvt/loop/lockstep_gate.h"

#include <cstdio>
#include <stdexcept>

namespace robdvt {

LockstepGate::LockstepGate(const LockstepParams& params, double period)
    : params_(params), period_(period) {
  if (!(period > 0.0)) throw std::invalid_argument("LockstepGate: the control period must be > 0");
  if (!(params.segmenter_lag >= 2.0 * period) || !(params.commander_lag >= 2.0 * period)) {
    throw std::invalid_argument("LockstepGate: the lags must be at least two control periods");
  }
}

template <typename Change>
void LockstepGate::writeFrames(Change change) {
  frames_sequence_.fetch_add(1, std::memory_order_acq_rel);
  change();
  frames_sequence_.fetch_add(1, std::memory_order_release);
}

LockstepGate::Frames LockstepGate::readFrames() const {
  while (true) {
    const std::uint64_t before = frames_sequence_.load(std::memory_order_acquire);
    if (before % 2 != 0) continue;  // the sensor thread is writing (a few stores)
    Frames frames;
    frames.due_index = due_index_.load(std::memory_order_relaxed);
    frames.due_time = due_time_.load(std::memory_order_relaxed);
    frames.published_index = published_index_.load(std::memory_order_relaxed);
    frames.published_time = published_time_.load(std::memory_order_relaxed);
    std::atomic_thread_fence(std::memory_order_acquire);
    if (frames_sequence_.load(std::memory_order_relaxed) == before) return frames;
  }
}

void LockstepGate::heard(Participant& who) {
  who.heard_at.store(Clock::now().time_since_epoch().count(), std::memory_order_relaxed);
  who.present.store(true, std::memory_order_release);
}

void LockstepGate::noteUsFrameDue(std::int64_t index, double due) {
  writeFrames([&] {
    due_index_.store(index, std::memory_order_relaxed);
    due_time_.store(due, std::memory_order_relaxed);
  });
  heard(ultrasound_);
}

void LockstepGate::noteUsFramePublished(std::int64_t index, double acquired) {
  writeFrames([&] {
    published_index_.store(index, std::memory_order_relaxed);
    published_time_.store(acquired, std::memory_order_relaxed);
  });
  heard(ultrasound_);
}

void LockstepGate::noteCommanderAck(double robot_time) {
  if (robot_time > commander_acked_.load(std::memory_order_relaxed)) {
    commander_acked_.store(robot_time, std::memory_order_relaxed);
  }
  commander_acks_.fetch_add(1, std::memory_order_relaxed);
  heard(commander_);
}

void LockstepGate::noteSegmenterAck(std::int64_t frame_index) {
  if (frame_index > answered_index_.load(std::memory_order_relaxed)) {
    answered_index_.store(frame_index, std::memory_order_relaxed);
  }
  segmenter_acks_.fetch_add(1, std::memory_order_relaxed);
  heard(segmenter_);
}

void LockstepGate::noteCommanderLeaving() { commander_.present.store(false, std::memory_order_release); }

void LockstepGate::noteSegmenterLeaving() { segmenter_.present.store(false, std::memory_order_release); }

bool LockstepGate::waitFor(Participant& who, bool needed, const char* name,
                           std::atomic<std::int64_t>& drops) const {
  if (!needed) {
    who.waiting = false;
    return false;
  }
  const Clock::time_point now = Clock::now();
  const Clock::time_point heard_at{Clock::duration(who.heard_at.load(std::memory_order_relaxed))};
  if (!who.waiting) {
    who.waiting = true;
    who.wait_start = now;
    return true;
  }
  if (heard_at > who.wait_start) who.wait_start = heard_at;  // silent only since its newest ack
  if (std::chrono::duration<double>(now - who.wait_start).count() < params_.participant_timeout) {
    return true;
  }
  who.waiting = false;
  who.present.store(false, std::memory_order_release);
  drops.fetch_add(1, std::memory_order_relaxed);
  // Between ticks of a lockstep loop (not real-time code): the one message of a drop.
  std::fprintf(stderr,
               "robdvt_controller: lockstep: the %s was silent for %g s of wall clock while the "
               "loop waited for it: no longer waited for (robot time runs on)\n",
               name, params_.participant_timeout);
  return false;
}

bool LockstepGate::holds(double robot_time) const {
  const Frames frames = readFrames();
  const double lag = params_.segmenter_lag;
  // The upcoming tick would pass the deadline of the frame due (or of the newest published one).
  const bool due_late = frames.due_index >= 0 && robot_time > frames.due_time + lag;
  const bool published_late = frames.published_index >= 0 && robot_time > frames.published_time + lag;
  const std::int64_t answered = answered_index_.load(std::memory_order_relaxed);
  const bool present_segmenter = segmenter_.present.load(std::memory_order_acquire);
  const bool render = ultrasound_.present.load(std::memory_order_acquire) && due_late &&
                      frames.published_index < frames.due_index;
  const bool answer = present_segmenter && ((due_late && answered < frames.due_index) ||
                                            (published_late && answered < frames.published_index));
  const bool command = commander_.present.load(std::memory_order_acquire) &&
                       robot_time > commander_acked_.load(std::memory_order_relaxed) + params_.commander_lag;
  // Every participant's wait is judged (and timed) on its own; the loop waits while any holds.
  const bool waiting_render = waitFor(ultrasound_, render, "ultrasound sensor thread", ultrasound_drops_);
  const bool waiting_answer = waitFor(segmenter_, answer, "segmenter", segmenter_drops_);
  const bool waiting_command = waitFor(commander_, command, "commander", commander_drops_);
  const bool hold = waiting_render || waiting_answer || waiting_command;
  const Clock::time_point now = Clock::now();
  bool paced = false;  // no commander: no faster than the wall clock (not counted as a wait)
  if (commander_.present.load(std::memory_order_acquire)) {
    unattended_ = false;
  } else if (!unattended_) {
    unattended_ = true;
    unattended_robot_ = robot_time;
    unattended_wall_ = now;
  } else {
    paced = robot_time - unattended_robot_ > std::chrono::duration<double>(now - unattended_wall_).count();
  }
  if (hold && !holding_) {
    holding_ = true;
    hold_start_ = now;
    waits_.fetch_add(1, std::memory_order_relaxed);
  } else if (!hold && holding_) {
    holding_ = false;
    wait_wall_s_.store(wait_wall_s_.load(std::memory_order_relaxed) +
                           std::chrono::duration<double>(now - hold_start_).count(),
                       std::memory_order_relaxed);
  }
  return hold || paced;
}

LockstepCounters LockstepGate::counters() const {
  LockstepCounters c;
  c.waits = waits_.load(std::memory_order_relaxed);
  c.wait_wall_s = wait_wall_s_.load(std::memory_order_relaxed);
  c.ultrasound_drops = ultrasound_drops_.load(std::memory_order_relaxed);
  c.commander_drops = commander_drops_.load(std::memory_order_relaxed);
  c.segmenter_drops = segmenter_drops_.load(std::memory_order_relaxed);
  c.commander_acks = commander_acks_.load(std::memory_order_relaxed);
  c.segmenter_acks = segmenter_acks_.load(std::memory_order_relaxed);
  return c;
}

}  // namespace robdvt
