#include "robdvt/loop/control_loop.h"

#include <time.h>

#include <algorithm>
#include <chrono>
#include <stdexcept>
#include <string>
#include <thread>

#include "robdvt/loop/faults.h"
#include "robdvt/robot/panda_limits.h"

namespace robdvt {
namespace {

using Clock = std::chrono::steady_clock;

double microsecondsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::micro>(Clock::now() - start).count();
}

SafetyLimits pandaSafetyLimits(const ControllerConfig& config) {
  SafetyLimits limits;
  limits.tau_max = toVector7d(kPandaTauMax);
  limits.tau_rate_max = config.tau_rate_max;
  limits.dq_max = toVector7d(kPandaDqMax);
  return limits;
}

constexpr std::int64_t kP99RefreshTicks = 1000;

}  // namespace

ControlLoop::ControlLoop(RobotInterface& robot, KdlModel& model, const ControllerConfig& config)
    : robot_(robot),
      model_(model),
      machine_(config),
      safety_(pandaSafetyLimits(config)),
      commander_timeout_(config.safety.commander_timeout),
      pedal_timeout_(config.interact.pedal_timeout) {
  const RobotState& state = robot_.state();
  computeTickKinematics(model_, state, kinematics_);
  TickContext context;
  context.t = state.time;
  context.dt = robot_.period();
  context.plan = &plan_;
  machine_.start(context, state, kinematics_);
  robot_time_.store(state.time);
}

bool ControlLoop::commanderSilent(double t) const {
  return commander_present_.load(std::memory_order_acquire) &&
         t - commander_heard_time_.load(std::memory_order_relaxed) > commander_timeout_;
}

bool ControlLoop::pedalPressed(double t) const {
  return pedal_pressed_.load(std::memory_order_acquire) &&
         t - pedal_heard_time_.load(std::memory_order_relaxed) <= pedal_timeout_;
}

bool ControlLoop::aheadOfCommander() const {
  if (!commander_present_.load(std::memory_order_acquire)) return false;
  const double heard = commander_heard_time_.load(std::memory_order_relaxed);
  return heard != abandoned_heartbeat_ && robot_.state().time - heard > 0.5 * commander_timeout_;
}

void ControlLoop::tick() {
  const Clock::time_point tick_start = Clock::now();
  const RobotState& state = robot_.state();
  TickSample sample;
  sample.tick = counters_.ticks;
  sample.state = state;
  sample.truth = robot_.simulationTruth();

  TickContext context;
  context.t = state.time;
  context.dt = robot_.period();
  context.plan = &plan_;
  context.commander_silent = commanderSilent(state.time);
  context.pedal_pressed = pedalPressed(state.time);
  if (!(state.q.allFinite() && state.dq.allFinite())) {
    machine_.fault(kFaultNonFiniteState, context, state, kinematics_);
  } else {
    computeTickKinematics(model_, state, kinematics_);
    while (path_inbox_.tryPop(incoming_plan_)) plan_pending_ = true;
    if (plan_pending_ && !machine_.usesPath()) {
      plan_ = incoming_plan_;
      plan_pending_ = false;
      machine_.clearPathOffset();
    }
    PathOffsetRequest offset;
    bool offset_wanted = false;
    while (path_offset_inbox_.tryPop(offset)) offset_wanted = true;
    if (offset_wanted) machine_.wantPathOffset(offset);
    ExamCommand command;
    if (inbox_.tryPop(command)) machine_.accept(context, command, state, kinematics_);
  }
  const Vector7d law_torque = machine_.torque(context, state, kinematics_);
  const unsigned safety_flags = safety_.apply(law_torque, state.dq, context.dt, sample.tau_command);
  if (safety_flags & SafetyFilter::kNonFinite) {
    machine_.fault(kFaultNonFiniteCommand, context, state, kinematics_);
  }
  if (safety_flags != SafetyFilter::kNone) ++counters_.safety_clamps;
  sample.tick_compute_us = microsecondsSince(tick_start);
  compute_times_.record(sample.tick_compute_us);

  sample.pose = kinematics_.pose;
  sample.twist = kinematics_.twist;
  sample.status = machine_.status();
  sample.path_model_id = plan_.empty() ? -1 : plan_.path.id();
  if (counters_.ticks % kP99RefreshTicks == kP99RefreshTicks - 1) {
    tick_compute_p99_us_ = compute_times_.percentile(0.99);
  }
  sample.tick_compute_p99_us = tick_compute_p99_us_;
  sample.late_ticks = counters_.late_ticks;
  sample.worst_lateness_us = counters_.worst_lateness_us;
  sample.safety_clamps = counters_.safety_clamps;
  emit(sample);

  const Clock::time_point step_start = Clock::now();
  robot_.step(sample.tau_command);
  step_times_.record(microsecondsSince(step_start));
  ++counters_.ticks;
  robot_time_.store(robot_.state().time, std::memory_order_relaxed);
}

void ControlLoop::addFastPacingGate(const FastPacingGate* gate) {
  if (pacing_gate_count_ == kMaxPacingGates) {
    throw std::logic_error("ControlLoop: more than " + std::to_string(kMaxPacingGates) + " pacing gates");
  }
  pacing_gates_[pacing_gate_count_++] = gate;
}

bool ControlLoop::gateHolds() const {
  const double t = robot_.state().time;
  bool holds = false;
  // Every gate is asked (a gate times its own waits), not only up to the first that holds.
  for (int i = 0; i < pacing_gate_count_; ++i) holds = pacing_gates_[i]->holds(t) || holds;
  return holds;
}

ControlLoop::SampleQueue& ControlLoop::attachOutput() {
  if (output_count_ == kMaxOutputs) {
    throw std::logic_error("ControlLoop: more than " + std::to_string(kMaxOutputs) + " outputs");
  }
  outputs_[output_count_] = std::make_unique<SampleQueue>();
  return *outputs_[output_count_++];
}

void ControlLoop::emit(const TickSample& sample) {
  for (int i = 0; i < output_count_; ++i) {
    if (!outputs_[i]->tryPush(sample)) ++counters_.dropped_samples;
  }
}

bool ControlLoop::outputsBackedUp() const {
  constexpr std::size_t kHalf = SampleQueue::capacity() / 2;
  for (int i = 0; i < output_count_; ++i) {
    if (outputs_[i]->size() > kHalf) return true;
  }
  return false;
}

void ControlLoop::run(double duration, Pacing pacing, const std::atomic<bool>& stop) {
  const double period = robot_.period();
  const auto ticks_to_run = static_cast<std::int64_t>(duration / period + 0.5);
  const double sim_start = robot_.state().time;
  const Clock::time_point wall_start = Clock::now();
  timespec deadline{};
  clock_gettime(CLOCK_MONOTONIC, &deadline);
  const long period_ns = static_cast<long>(period * 1e9);
  for (std::int64_t k = 0; k < ticks_to_run && !stop.load(std::memory_order_relaxed); ++k) {
    if (pacing == Pacing::kFast) {
      while (outputsBackedUp() && !stop.load(std::memory_order_relaxed)) {
        std::this_thread::sleep_for(std::chrono::microseconds(200));
      }
      const Clock::time_point wait_start = Clock::now();
      while (aheadOfCommander() && !stop.load(std::memory_order_relaxed)) {
        if (std::chrono::duration<double>(Clock::now() - wait_start).count() >= kFastCommanderGrace) {
          abandoned_heartbeat_ = commander_heard_time_.load(std::memory_order_relaxed);
          break;
        }
        std::this_thread::sleep_for(std::chrono::microseconds(100));
      }
      // A gate's answer comes from another thread or process: poll from 20 µs, backing off to
      // 500 µs while the wait goes on (a long wait is a busy segmenter or workflow).
      for (auto pause = std::chrono::microseconds(20); gateHolds() && !stop.load(std::memory_order_relaxed);
           pause = std::min(2 * pause, std::chrono::microseconds(500))) {
        std::this_thread::sleep_for(pause);
      }
    }
    tick();
    if (pacing == Pacing::kRealtime) {
      deadline.tv_nsec += period_ns;
      while (deadline.tv_nsec >= 1000000000L) {
        deadline.tv_nsec -= 1000000000L;
        ++deadline.tv_sec;
      }
      timespec now{};
      clock_gettime(CLOCK_MONOTONIC, &now);
      const double lateness_us = (now.tv_sec - deadline.tv_sec) * 1e6 + (now.tv_nsec - deadline.tv_nsec) * 1e-3;
      if (lateness_us > 0.0) {
        ++counters_.late_ticks;
        counters_.worst_lateness_us = std::max(counters_.worst_lateness_us, lateness_us);
        deadline = now;  // re-anchor: the next tick is one period from now, no catch-up burst
      } else {
        clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &deadline, nullptr);
      }
    }
  }
  counters_.wall_time += std::chrono::duration<double>(Clock::now() - wall_start).count();
  counters_.sim_time += robot_.state().time - sim_start;
}

}  // namespace robdvt
