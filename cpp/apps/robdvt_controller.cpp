// robdvt_controller: the 1 kHz controller process on the simulated robot world.
//   robdvt_controller --phantom FILE [--realtime|--fast|--lockstep] [--duration S] [--trace FILE.csv]
//                     [--lcm-url URL] [--session-key FILE] [--config FILE] [--summary FILE.json]
//                     [--no-sensors] [--us-rate HZ] [--rgbd-rate HZ] [--rt-priority N]
//                     [--motion FILE.yaml]
#include <algorithm>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>

#include "robdvt/core/data_paths.h"
#include "robdvt/core/realtime_thread.h"
#include "robdvt/lcm/lcm_bridge.h"
#include "robdvt/loop/control_loop.h"
#include "robdvt/loop/controller_config.h"
#include "robdvt/loop/faults.h"
#include "robdvt/loop/trace_writer.h"
#include "robdvt/robot/kdl_model.h"
#include "robdvt/sim/mujoco_robot.h"
#include "robdvt/robot/panda_limits.h"
#include "robdvt/sim/mujoco_world.h"
#include "robdvt/sim/phantom_spec.h"
#include "robdvt/sim/hand_wrench_input.h"
#include "robdvt/sim_lcm/operator_wrench_subscriber.h"
#include "robdvt/sim_lcm/sensor_thread.h"

namespace {

std::atomic<bool> g_stop{false};

void onSignal(int) { g_stop = true; }

constexpr const char* kUsage =
    "usage: robdvt_controller --phantom FILE [--realtime | --fast | --lockstep] [--duration S]\n"
    "                         [--trace FILE.csv] [--lcm-url URL] [--session-key FILE]\n"
    "                         [--config FILE]\n"
    "                         [--summary FILE.json] [--no-lcm]\n"
    "                         [--no-sensors] [--us-rate HZ] [--rgbd-rate HZ]\n"
    "                         [--motion FILE.yaml]\n"
    "\n"
    "Runs the 1 kHz robdvt controller on the MuJoCo world built from a phantom spec. With LCM on,\n"
    "the simulated clinician's hand acts on the probe handle through SIM_OPERATOR_WRENCH (in\n"
    "--fast, in lockstep with it) and the foot pedal arrives on PEDAL.\n"
    "  --phantom FILE     phantom YAML (models/phantoms/default.yaml)\n"
    "  --realtime         pace ticks to the wall clock (default)\n"
    "  --fast             run the simulation in lockstep as fast as possible\n"
    "  --lockstep         --fast, and robot time also waits for the answers the exam needs: its\n"
    "                     owner's and seg serve's LOCKSTEP_ACK (config section lockstep)\n"
    "  --duration S       stop after S seconds of robot time (default: until SIGINT/SIGTERM)\n"
    "  --trace FILE.csv   record every tick (state, command, reference, timing)\n"
    "  --lcm-url URL      LCM provider (default: LCM_DEFAULT_URL or udpm multicast, TTL 0)\n"
    "  --session-key FILE the session's key (default: $ROBDVT_SESSION_KEY; required with LCM):\n"
    "                     EXAM_COMMAND, PATH_MODEL, PATH_OFFSET, PEDAL and SIM_OPERATOR_WRENCH\n"
    "                     without its HMAC-SHA256, or replayed, are dropped (`robdvt session-key\n"
    "                     FILE` writes one; give the same file to every commander)\n"
    "  --config FILE      controller parameters (default: config/controller.yaml)\n"
    "  --summary FILE     write timing statistics as JSON at exit\n"
    "  --no-lcm           do not open LCM (benchmarks of the loop alone)\n"
    "  --no-sensors       no simulated ultrasound / RGBD camera (US_FRAME, CAMERA_RGBD)\n"
    "  --us-rate HZ       ultrasound frames per second of robot time (default 30, 0 = off)\n"
    "  --rgbd-rate HZ     periodic RGBD frames per second (default 0.2; 0 = on CAMERA_REQUEST only)\n"
    "  --motion FILE      the patient moves by this motion scenario (scenarios/motion/*.yaml; times\n"
    "                     in s of robot time); its true pose is published on PHANTOM_TRUTH\n"
    "  --rt-priority N    SCHED_FIFO priority of the tick thread with --realtime (1-99, default 80;\n"
    "                     0 = ordinary scheduling); memory is locked when permitted\n"
    "\n"
    "Exit status: 0 done, 1 error, 2 bad arguments or input files (config, phantom, motion,\n"
    "trace, summary: the message names the file and field), 3 ended in FAULT (the summary is still\n"
    "printed), 4 the trace could not be written completely.\n";

struct Options {
  std::string phantom;
  std::string config = robdvt::dataPath("config/controller.yaml");
  std::string urdf = robdvt::dataPath("models/panda/panda.urdf");
  std::string trace;
  std::string summary;
  std::string lcm_url;
  std::string session_key;  // --session-key; empty: $ROBDVT_SESSION_KEY
  std::string motion;       // --motion; empty: the patient holds still
  bool use_lcm = true;
  bool sensors = true;
  double us_rate = 30.0;
  double rgbd_rate = 0.2;
  robdvt::Pacing pacing = robdvt::Pacing::kRealtime;
  bool lockstep = false;  // kFast with a LockstepGate
  double duration = 1e12;
  int rt_priority = 80;
};

[[noreturn]] void usageError(const std::string& message) {
  std::cerr << "robdvt_controller: " << message << "\n\n" << kUsage;
  std::exit(2);
}

Options parseOptions(int argc, char** argv) {
  Options options;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const auto value = [&](const char* name) -> std::string {
      if (i + 1 >= argc) usageError(std::string(name) + " needs a value");
      return argv[++i];
    };
    if (arg == "--help" || arg == "-h") {
      std::cout << kUsage;
      std::exit(0);
    } else if (arg == "--phantom") {
      options.phantom = value("--phantom");
    } else if (arg == "--config") {
      options.config = value("--config");
    } else if (arg == "--trace") {
      options.trace = value("--trace");
    } else if (arg == "--summary") {
      options.summary = value("--summary");
    } else if (arg == "--lcm-url") {
      options.lcm_url = value("--lcm-url");
    } else if (arg == "--session-key") {
      options.session_key = value("--session-key");
    } else if (arg == "--motion") {
      options.motion = value("--motion");
    } else if (arg == "--no-lcm") {
      options.use_lcm = false;
    } else if (arg == "--no-sensors") {
      options.sensors = false;
    } else if (arg == "--us-rate" || arg == "--rgbd-rate") {
      const std::string text = value(arg.c_str());
      char* end = nullptr;
      const double rate = std::strtod(text.c_str(), &end);
      if (end == text.c_str() || *end != '\0' || !(rate >= 0.0) || rate > 1000.0) {
        usageError(arg + ": expected a rate in [0, 1000] Hz, got '" + text + "'");
      }
      (arg == "--us-rate" ? options.us_rate : options.rgbd_rate) = rate;
    } else if (arg == "--rt-priority") {
      const std::string text = value("--rt-priority");
      char* end = nullptr;
      const long priority = std::strtol(text.c_str(), &end, 10);
      if (end == text.c_str() || *end != '\0' || priority < 0 || priority > 99) {
        usageError("--rt-priority: expected a priority in [0, 99], got '" + text + "'");
      }
      options.rt_priority = static_cast<int>(priority);
    } else if (arg == "--realtime") {
      options.pacing = robdvt::Pacing::kRealtime;
      options.lockstep = false;
    } else if (arg == "--fast") {
      options.pacing = robdvt::Pacing::kFast;
      options.lockstep = false;
    } else if (arg == "--lockstep") {
      options.pacing = robdvt::Pacing::kFast;
      options.lockstep = true;
    } else if (arg == "--duration") {
      const std::string text = value("--duration");
      char* end = nullptr;
      options.duration = std::strtod(text.c_str(), &end);
      if (end == text.c_str() || *end != '\0' || !(options.duration > 0.0)) {
        usageError("--duration: expected a positive number of seconds, got '" + text + "'");
      }
    } else {
      usageError("unknown argument '" + arg + "'");
    }
  }
  if (options.phantom.empty()) usageError("--phantom FILE is required");
  if (options.lockstep && !options.use_lcm) usageError("--lockstep needs LCM (drop --no-lcm)");
  return options;
}

// What the controller reads before it starts: every problem here is bad input (exit 2).
struct Inputs {
  robdvt::ControllerConfig config;
  robdvt::PhantomSpec spec;
  robdvt::SessionKey session_key{};  // with LCM only
  robdvt::MotionScenario motion{};    // still without --motion
};

// An output file that cannot be written is bad input too, found before anything runs (the
// trace is then written by TraceWriter, the summary at exit).
void checkWritable(const std::string& path, const char* option) {
  std::ofstream file(path);
  if (!file) {
    throw std::runtime_error(std::string(option) + " " + path + ": cannot open it for writing");
  }
}

Inputs loadInputs(const Options& options) {
  Inputs inputs{robdvt::loadControllerConfig(options.config), robdvt::loadPhantomSpec(options.phantom)};
  if (!options.motion.empty()) inputs.motion = robdvt::loadMotionScenario(options.motion);
  if (!options.trace.empty()) checkWritable(options.trace, "--trace");
  if (!options.summary.empty()) checkWritable(options.summary, "--summary");
  if (options.use_lcm) {
    const std::string path = robdvt::sessionKeyPath(options.session_key);
    if (path.empty()) {
      throw std::runtime_error(
          "no session key: give --session-key FILE or set ROBDVT_SESSION_KEY (with LCM every "
          "command must be signed with it; `robdvt session-key FILE` writes one)");
    }
    auto key = robdvt::readSessionKeyFile(path);
    if (auto* problem = std::get_if<std::string>(&key)) throw std::runtime_error(*problem);
    inputs.session_key = std::get<robdvt::SessionKey>(key);
  }
  return inputs;
}

std::string jsonString(const std::string& text) {
  std::string out = "\"";
  for (const char c : text) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

std::string summaryJson(const robdvt::ControlLoop& loop, const robdvt::LcmBridge* bridge,
                        const robdvt::OperatorWrenchSubscriber* hand,
                        const robdvt::RealtimeSetup& realtime, const robdvt::LockstepGate* lockstep) {
  const auto& compute = loop.tickComputeTimes();
  const auto& step = loop.robotStepTimes();
  const auto& counters = loop.counters();
  std::ostringstream json;
  json << "{\"ticks\": " << counters.ticks << ", \"sim_time_s\": " << counters.sim_time
       << ", \"wall_time_s\": " << counters.wall_time << ", \"realtime_factor\": "
       << (counters.wall_time > 0 ? counters.sim_time / counters.wall_time : 0.0)
       << ", \"tick_compute_us\": {\"p50\": " << compute.percentile(0.5)
       << ", \"p99\": " << compute.percentile(0.99) << ", \"max\": " << compute.max()
       << "}, \"sim_step_us\": {\"p50\": " << step.percentile(0.5)
       << ", \"p99\": " << step.percentile(0.99) << ", \"max\": " << step.max()
       << "}, \"late_ticks\": " << counters.late_ticks
       << ", \"worst_lateness_us\": " << counters.worst_lateness_us
       << ", \"safety_clamps\": " << counters.safety_clamps
       << ", \"dropped_samples\": " << counters.dropped_samples
       << ", \"dropped_commands\": " << (bridge ? bridge->droppedCommands() : 0)
       << ", \"rejected_paths\": " << (bridge ? bridge->rejectedPaths() : 0)
       << ", \"published_samples\": " << (bridge ? bridge->publishedSamples() : 0)
       << ", \"skipped_publications\": " << (bridge ? bridge->skippedSamples() : 0)
       << ", \"pedal_messages\": " << (bridge ? bridge->pedalMessages() : 0)
       << ", \"dropped_pedal_messages\": " << (bridge ? bridge->droppedPedalMessages() : 0)
       << ", \"operator_wrenches\": " << (hand ? hand->received() : 0)
       << ", \"dropped_operator_wrenches\": " << (hand ? hand->dropped() : 0)
       << ", \"unauthenticated_messages\": " << (bridge ? bridge->authRejections().summary().unauthenticated : 0)
       << ", \"replayed_messages\": " << (bridge ? bridge->authRejections().summary().replayed : 0)
       << ", \"scheduling\": {\"fifo\": " << (realtime.fifo ? "true" : "false")
       << ", \"priority\": " << realtime.priority
       << ", \"lcm_priority\": " << realtime.lcm_priority
       << ", \"memory_locked\": " << (realtime.memory_locked ? "true" : "false")
       << ", \"problems\": " << jsonString(realtime.problems) << "}";
  if (lockstep != nullptr) {
    const robdvt::LockstepCounters c = lockstep->counters();
    json << ", \"lockstep\": {\"waits\": " << c.waits << ", \"wait_wall_s\": " << c.wait_wall_s
         << ", \"commander_acks\": " << c.commander_acks << ", \"segmenter_acks\": " << c.segmenter_acks
         << ", \"commander_drops\": " << c.commander_drops << ", \"segmenter_drops\": " << c.segmenter_drops
         << ", \"ultrasound_drops\": " << c.ultrasound_drops
         << ", \"dropped_acks\": " << (bridge ? bridge->droppedLockstepAcks() : 0) << "}";
  }
  json
       << ", \"final_mode\": \""
       << robdvt::examModeName(loop.status().mode) << "\"}";
  return json.str();
}

}  // namespace

// Exit codes: 0 done, 1 error, 2 bad arguments or input, 3 ended in FAULT, 4 the trace is incomplete.
constexpr int kExitBadInput = 2;
constexpr int kExitEndedInFault = 3;
constexpr int kLcmPriorityBelowTick = 10;  // the LCM thread's SCHED_FIFO priority under the tick's
constexpr int kExitTraceFailed = 4;

int main(int argc, char** argv) {
  const Options options = parseOptions(argc, argv);
  Inputs inputs;
  try {
    inputs = loadInputs(options);
  } catch (const std::exception& error) {
    std::cerr << "robdvt_controller: error: " << error.what() << "\n";
    return kExitBadInput;
  }
  try {
    const robdvt::ControllerConfig& config = inputs.config;
    const robdvt::PhantomSpec& spec = inputs.spec;
    robdvt::MujocoWorld world(spec);
    world.setConfiguration(robdvt::toVector7d(robdvt::kPandaReadyPose));
    if (!inputs.motion.still()) world.setPatientMotion(inputs.motion);
    robdvt::MujocoRobot robot(world, options.urdf, robdvt::robotSimNoise(spec));
    robdvt::KdlModel model(options.urdf);
    auto loop = std::make_unique<robdvt::ControlLoop>(robot, model, config);
    robdvt::HandWrenchInput hand_input;
    std::unique_ptr<robdvt::LockstepGate> lockstep;
    if (options.lockstep) {
      if (options.sensors && options.us_rate > 0.0 &&
          config.lockstep.segmenter_lag >= 1.0 / options.us_rate) {
        usageError("--lockstep: lockstep.segmenter_lag (" + std::to_string(config.lockstep.segmenter_lag) +
                   " s) must be below the US frame period (1/--us-rate = " +
                   std::to_string(1.0 / options.us_rate) + " s)");
      }
      lockstep = std::make_unique<robdvt::LockstepGate>(config.lockstep, robot.period());
      loop->addFastPacingGate(lockstep.get());
    }

    std::unique_ptr<robdvt::LcmBridge> bridge;
    if (options.use_lcm) {
      constexpr double kFastPublishRate = 1000.0;  // per wall-clock second, see LcmBridge
      bridge = std::make_unique<robdvt::LcmBridge>(
          *loop, config, options.lcm_url, options.urdf, inputs.session_key,
          options.pacing == robdvt::Pacing::kFast ? kFastPublishRate : 0.0, lockstep.get());
    }
    std::unique_ptr<robdvt::OperatorWrenchSubscriber> hand;
    if (options.use_lcm) {
      hand = std::make_unique<robdvt::OperatorWrenchSubscriber>(
          hand_input, *loop, options.lcm_url, inputs.session_key, bridge->authRejections());
      robot.setHandWrenchInput(&hand_input);
      loop->addFastPacingGate(&hand_input);
    }
    std::unique_ptr<robdvt::SensorThread> sensors;
    if (options.use_lcm && options.sensors) {
      robdvt::SensorThreadOptions sensor_options;
      sensor_options.lcm_url = options.lcm_url;
      sensor_options.us_rate = options.us_rate;
      sensor_options.rgbd_rate = options.rgbd_rate;
      sensor_options.lockstep = lockstep.get();
      sensors = std::make_unique<robdvt::SensorThread>(*loop, world.phantom(), sensor_options);
    }
    std::unique_ptr<robdvt::TraceWriter> trace;
    if (!options.trace.empty()) trace = std::make_unique<robdvt::TraceWriter>(*loop, options.trace);

    std::signal(SIGINT, onSignal);
    std::signal(SIGTERM, onSignal);
    if (bridge) bridge->start();
    if (hand) hand->start();
    if (sensors) sensors->start();
    if (trace) trace->start();
    // After the helper threads exist (they keep ordinary scheduling), the tick's own thread.
    robdvt::RealtimeSetup realtime;
    if (options.pacing == robdvt::Pacing::kRealtime) {
      realtime = robdvt::makeCurrentThreadRealtime(options.rt_priority);
      if (bridge && realtime.fifo) {
        // Below the tick, above everything ordinary: its heartbeats feed the watchdog.
        const int lcm_priority = std::max(1, realtime.priority - kLcmPriorityBelowTick);
        const std::string problem = bridge->raiseThreadPriority(lcm_priority);
        if (problem.empty()) {
          realtime.lcm_priority = lcm_priority;
        } else {
          realtime.problems += (realtime.problems.empty() ? "" : "; ") + ("LCM thread " + problem);
        }
      }
    }
    std::fprintf(stderr, "robdvt_controller: phantom '%s'%s, %s, %s%s\n", spec.name.c_str(),
                 inputs.motion.still() ? "" : (", patient motion " + options.motion).c_str(),
                 options.lockstep ? "lockstep" : options.pacing == robdvt::Pacing::kFast ? "fast" : "realtime",
                 options.use_lcm ? "LCM on" : "LCM off",
                 options.pacing == robdvt::Pacing::kRealtime ? (", " + realtime.describe()).c_str() : "");
    loop->run(options.duration, options.pacing, g_stop);
    if (bridge) bridge->stop();
    if (hand) hand->stop();
    if (sensors) sensors->stop();
    if (trace) trace->stop();

    std::string summary = summaryJson(*loop, bridge.get(), hand.get(), realtime, lockstep.get());
    if (sensors) summary.insert(summary.size() - 1, ", \"sensors\": " + sensors->summaryJson());
    if (!inputs.motion.still()) {
      int flinches = 0;
      for (int i = 0; i < inputs.motion.count; ++i) flinches += world.patientMotion().flinchFirings(i);
      summary.insert(summary.size() - 1, ", \"patient_motion\": {\"scenario\": " + jsonString(options.motion) +
                                             ", \"motions\": " + std::to_string(inputs.motion.count) +
                                             ", \"flinches\": " + std::to_string(flinches) + "}");
    }
    std::cout << summary << std::endl;
    if (!options.summary.empty()) {
      std::ofstream file(options.summary);
      if (!file) throw std::runtime_error(options.summary + ": cannot write the summary");
      file << summary << "\n";
    }
    if (trace && trace->writeFailed()) {
      std::cerr << "robdvt_controller: error: writing the trace " << options.trace
                << " failed (disk full?): rows after the failure are missing\n";
      return kExitTraceFailed;
    }
    if (loop->status().mode == robdvt::ExamMode::kFault) {
      std::cerr << "robdvt_controller: ended in FAULT ("
                << robdvt::faultNames(loop->status().fault_flags)
                << "): the robot was held where the fault stopped it\n";
      return kExitEndedInFault;
    }
  } catch (const std::exception& error) {
    std::cerr << "robdvt_controller: error: " << error.what() << "\n";
    return 1;
  }
  return 0;
}
