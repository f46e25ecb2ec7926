// The simulated sensors in the controller process, on their own thread: ultrasound B-mode frames
// on US_FRAME at `us_rate` and RGBD frames on CAMERA_RGBD at `rgbd_rate` and whenever a
// camera_request_t arrives on CAMERA_REQUEST (answered with the next capture, carrying its id).
//
// Snapshot rule: the thread receives every tick's TickSample through its own output queue of the
// ControlLoop (lock-free SPSC, attached in the constructor), keeps only the newest, and builds each
// frame from that snapshot alone: the US frame from the sample's probe pose T_B_P and twist (contact
// from its own TissueContact, the world's spring model), the RGBD frame from the sample's q in the
// camera's own render model; both with the patient's pose of the sample (SimulationTruth
// phantom_pose and phantom_twist: the world's moving phantom). It never touches the loop's world or its mjData, and never blocks
// the tick. Frames are stamped with the sample's robot time and pose ("at acquisition").
//
// Schedule: frame times follow robot time (state.time), so --fast runs get the same frame spacing
// in robot time; a frame that falls behind by more than one period is skipped (counted).
// Lockstep (options.lockstep, robdvt_controller --lockstep): every sample is looked at in order
// and each US frame is made from the first tick at or after its due time, so frames are acquired
// exactly on schedule; the thread tells the gate which frame is due and which it published, the
// loop waits for it (loop/lockstep_gate.h), frames carry answer_awaited, and the thread keeps
// ordinary scheduling (the loop waits for it: SCHED_IDLE would only slow the run down).
// Scheduling: the thread runs SCHED_IDLE (default; it only gets CPU time nothing else wants and is
// preempted at once when the tick's thread wakes) or SCHED_BATCH at nice +`nice`, set before it
// creates the renderer so that OSMesa's worker threads inherit it. On a saturated machine the
// sensors then skip frames (counted) rather than delay the tick.
//
// Units: SI; rates in Hz of robot time (0 disables the periodic stream). Not real-time code.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>

#include "robdvt/lcm/channels.h"
#include "robdvt/loop/control_loop.h"
#include "robdvt/loop/lockstep_gate.h"
#include "robdvt/sim/phantom.h"
#include "robdvt/sim/rgbd_camera.h"
#include "robdvt/sim/ultrasound_simulator.h"

namespace lcm {
class LCM;
class ReceiveBuffer;
}  // namespace lcm

namespace robdvt {


struct SensorThreadOptions {
  std::string lcm_url;        // empty: LCM's default provider
  double us_rate = 30.0;      // Hz; 0 = no ultrasound frames
  // Hz of periodic RGBD frames; 0 = on request only. Low by default: each 640×480 frame is a
  // 1.5 MB multicast burst that every LCM subscriber's socket (and the kernel) must absorb.
  double rgbd_rate = 0.2;
  bool rgbd = true;           // false: no camera at all (no renderer is created)
  bool idle_scheduling = true;  // SCHED_IDLE; false: SCHED_BATCH at nice +`nice`
  int nice = 10;              // added niceness (SCHED_BATCH only)
  UltrasoundParams us_params;  // appearance; the image geometry is the phantom's scanner presets
  RgbdCameraOptions camera;
  LockstepGate* lockstep = nullptr;  // lockstep: the gate the loop waits at (outlives the thread)
};

struct SensorCounters {
  std::int64_t us_frames = 0;
  std::int64_t us_skipped = 0;       // periods skipped because the thread fell behind
  std::int64_t rgbd_frames = 0;
  std::int64_t rgbd_requests = 0;    // requests received (several before one capture: one answer)
  std::int64_t rgbd_skipped = 0;
  std::int64_t rejected_requests = 0;  // CAMERA_REQUEST messages that did not decode
  double us_compute_max_ms = 0.0;    // contact + B-mode + LCM publish
  double us_compute_mean_ms = 0.0;
  double rgbd_compute_max_ms = 0.0;  // capture + LCM publish
  double rgbd_compute_mean_ms = 0.0;
};

class SensorThread {
 public:
  // Attaches an output queue to `loop` (so: before loop.run(), on the loop's thread) and opens
  // LCM. `phantom` must outlive the thread. Throws std::runtime_error if LCM cannot be opened.
  SensorThread(ControlLoop& loop, const Phantom& phantom, const SensorThreadOptions& options);
  ~SensorThread();
  SensorThread(const SensorThread&) = delete;
  SensorThread& operator=(const SensorThread&) = delete;

  // Starts the thread and waits until its simulators and camera exist; rethrows the ultrasound
  // simulator's construction error on the caller's thread. A camera that cannot be made (e.g. no
  // OSMesa) is reported on stderr and leaves CAMERA_RGBD off; ultrasound still runs.
  void start();
  // Stops and joins the thread (idempotent).
  void stop();

  // Consistent once stop() returned; approximate while running.
  SensorCounters counters() const;
  // The counters as a JSON object (for the controller's summary).
  std::string summaryJson() const;

 private:
  struct State;

  void run();
  void onCameraRequest(const lcm::ReceiveBuffer* buffer, const std::string& channel);
  // Returns the published frame's index.
  std::int64_t publishUltrasound(const TickSample& sample);
  void publishRgbd(const TickSample& sample, std::int64_t request_id);

  ControlLoop::SampleQueue& samples_;
  const Phantom& phantom_;
  SensorThreadOptions options_;
  std::unique_ptr<lcm::LCM> lcm_;
  std::unique_ptr<State> state_;
  std::thread thread_;
  std::atomic<bool> running_{false};
};

}  // namespace robdvt
