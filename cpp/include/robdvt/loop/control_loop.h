// The owner of the 1 kHz tick. Each tick: read the robot state, compute the probe kinematics
// once, take at most one new command from the inbox, run the exam state machine, pass the torque
// through the safety filter, and step the robot. Outputs leave through lock-free queues to the
// LCM bridge and the trace writer; nothing in tick() allocates, locks or does I/O.
//
// Pacing: kRealtime sleeps to absolute 1 kHz deadlines; a tick that ends after its deadline is
// counted late (with the worst lateness) and the schedule re-anchors to now, so an overrun never
// causes a burst of catch-up ticks; kFast runs the
// simulation in lockstep as fast as it can, pausing between ticks (never inside one) while an
// attached output queue is more than half full, so recordings are never lost, and while it is
// more than half a commander_timeout of robot time ahead of the commander's last heartbeat, in
// every mode (the owner's hold on the controller lapses after commander_timeout of robot time in
// any mode, the watchdog's in the contact modes), so that both measure a silent commander, not a
// fast simulation; that wait lasts at most kFastCommanderGrace of wall clock per silence, after
// which the loop runs on until the commander is heard again (a dead commander is detected), and
// while an attached FastPacingGate holds: a simulated input that answers the robot's state in
// lockstep (the simulated clinician's hand), or the LockstepGate of robdvt_controller --lockstep
// (loop/lockstep_gate.h: robot time waits for the commander's and the segmenter's answers).
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <limits>
#include <memory>

#include "robdvt/control/safety_filter.h"
#include "robdvt/core/spsc_queue.h"
#include "robdvt/core/timing_histogram.h"
#include "robdvt/loop/controller_config.h"
#include "robdvt/loop/exam_state_machine.h"
#include "robdvt/loop/fast_pacing_gate.h"
#include "robdvt/robot/kdl_model.h"
#include "robdvt/robot/robot_interface.h"

namespace robdvt {

enum class Pacing { kRealtime, kFast };


// Everything one tick publishes or records.
struct TickSample {
  std::int64_t tick = 0;
  RobotState state;                // as read at the start of the tick
  Pose pose;                       // T_B_P from the robot model
  Vector6d twist = Vector6d::Zero();
  Vector7d tau_command = Vector7d::Zero();  // safety-filtered, without gravity
  ControllerStatus status;
  std::int64_t path_model_id = -1;  // -1: no path model
  double tick_compute_us = 0.0;
  double tick_compute_p99_us = 0.0;  // running, refreshed once per second of ticks
  std::int64_t late_ticks = 0;
  double worst_lateness_us = 0.0;  // the latest a tick ended after its deadline so far
  std::int64_t safety_clamps = 0;
  SimulationTruth truth;  // the backend's ground truth with this state (NaN on hardware)
};

struct LoopCounters {
  std::int64_t ticks = 0;
  std::int64_t late_ticks = 0;        // ticks that ended after their deadline (kRealtime)
  double worst_lateness_us = 0.0;     // the most a tick ended after its deadline, µs
  std::int64_t safety_clamps = 0;     // ticks where the safety filter changed the command
  std::int64_t dropped_samples = 0;   // output samples lost because a queue was full (kRealtime)
  double wall_time = 0.0;             // s spent in run()
  double sim_time = 0.0;              // s of robot time advanced in run()
};

class ControlLoop {
 public:
  using CommandInbox = SpscQueue<ExamCommand, 64>;
  using PathInbox = SpscQueue<PathPlan, 2>;
  using PathOffsetInbox = SpscQueue<PathOffsetRequest, 16>;
  using SampleQueue = SpscQueue<TickSample, 8192>;

  ControlLoop(RobotInterface& robot, KdlModel& model, const ControllerConfig& config);

  static constexpr int kMaxOutputs = 4;

  // Producer: the LCM bridge thread.
  CommandInbox& inbox() { return inbox_; }
  // Validated, reachable path plans (producer: the bridge). The newest is taken when no contact
  // mode uses the current one.
  PathInbox& pathInbox() { return path_inbox_; }
  // Validated path offsets from the owner (producer: the bridge); each tick takes the newest
  // (ExamStateMachine::wantPathOffset). A new path model clears the offset when it comes into use.
  PathOffsetInbox& pathOffsetInbox() { return path_offset_inbox_; }
  // The commander (the owner of EXAM_COMMAND) was heard at robot time `robot_time` (producer: the
  // bridge); present = false when no one owns the controller.
  void noteCommander(bool present, double robot_time) {
    commander_heard_time_.store(robot_time, std::memory_order_relaxed);
    commander_present_.store(present, std::memory_order_release);
  }
  // The foot pedal was heard at robot time `robot_time` (producer: the bridge). The tick sees it
  // pressed until virtual_fixture.pedal_timeout of robot time passes without a message.
  void notePedal(bool pressed, double robot_time) {
    pedal_heard_time_.store(robot_time, std::memory_order_relaxed);
    pedal_pressed_.store(pressed, std::memory_order_release);
  }
  // One more gate kFast waits for between ticks (at most kMaxPacingGates). Call before run();
  // `gate` must outlive it. Throws std::logic_error beyond kMaxPacingGates.
  void addFastPacingGate(const FastPacingGate* gate);
  static constexpr int kMaxPacingGates = 4;
  // Robot time of the latest tick, s (any thread).
  double robotTime() const { return robot_time_.load(std::memory_order_relaxed); }
  // A new output queue that receives every tick's sample from now on (LCM bridge, trace writer,
  // sensor thread, ...). Call before run(), from the thread that will run the loop; its single
  // consumer is the caller's thread of choice. Throws std::logic_error beyond kMaxOutputs.
  SampleQueue& attachOutput();

  // One control tick (real-time safe).
  void tick();
  // Ticks until `duration` s of robot time have passed or `stop` becomes true.
  void run(double duration, Pacing pacing, const std::atomic<bool>& stop);

  const TimingHistogram& tickComputeTimes() const { return compute_times_; }
  const TimingHistogram& robotStepTimes() const { return step_times_; }
  const LoopCounters& counters() const { return counters_; }
  const ControllerStatus& status() const { return machine_.status(); }
  const TickKinematics& kinematics() const { return kinematics_; }
  const PathPlan& plan() const { return plan_; }
  const PathModel& path() const { return plan_.path; }

  // Wall-clock time kFast waits for a heartbeat before letting the watchdog see the silence.
  static constexpr double kFastCommanderGrace = 2.0;  // s

 private:
  void emit(const TickSample& sample);
  bool outputsBackedUp() const;
  bool commanderSilent(double t) const;
  bool aheadOfCommander() const;
  bool pedalPressed(double t) const;
  bool gateHolds() const;

  RobotInterface& robot_;
  KdlModel& model_;
  ExamStateMachine machine_;
  SafetyFilter safety_;
  CommandInbox inbox_;
  PathInbox path_inbox_;
  PathOffsetInbox path_offset_inbox_;
  PathPlan plan_;
  PathPlan incoming_plan_;
  bool plan_pending_ = false;
  double commander_timeout_ = 0.5;  // s of robot time
  std::atomic<bool> commander_present_{false};
  std::atomic<double> commander_heard_time_{0.0};
  std::atomic<double> robot_time_{0.0};
  double pedal_timeout_ = 0.3;  // s of robot time
  std::atomic<bool> pedal_pressed_{false};
  std::atomic<double> pedal_heard_time_{0.0};
  // The commander heartbeat kFast waited kFastCommanderGrace for in vain (robot time, s; NaN:
  // none): the loop does not wait for that silence again.
  double abandoned_heartbeat_ = std::numeric_limits<double>::quiet_NaN();
  std::array<const FastPacingGate*, kMaxPacingGates> pacing_gates_{};
  int pacing_gate_count_ = 0;
  std::array<std::unique_ptr<SampleQueue>, kMaxOutputs> outputs_;
  int output_count_ = 0;
  TickKinematics kinematics_;
  TimingHistogram compute_times_;
  TimingHistogram step_times_;
  LoopCounters counters_;
  double tick_compute_p99_us_ = 0.0;
};

}  // namespace robdvt
