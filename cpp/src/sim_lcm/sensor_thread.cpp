#include "robdvt/sim_lcm/sensor_thread.h"

#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <future>
#include <mutex>
#include <sstream>
#include <stdexcept>

#include <lcm/lcm-cpp.hpp>

#include "robdvt/lcm/lcm_decode.h"
#include "robdvt_lcm/camera_request_t.hpp"
#include "robdvt_lcm/rgbd_frame_t.hpp"
#include "robdvt_lcm/us_frame_t.hpp"

namespace robdvt {
namespace {

using Clock = std::chrono::steady_clock;

std::int64_t toMicroseconds(double seconds) { return static_cast<std::int64_t>(std::llround(seconds * 1e6)); }

void copyPose(const Eigen::Vector3d& position, const Eigen::Quaterniond& q, double (&out_position)[3],
              double (&out_orientation)[4]) {
  for (int k = 0; k < 3; ++k) out_position[k] = position[k];
  out_orientation[0] = q.w();
  out_orientation[1] = q.x();
  out_orientation[2] = q.y();
  out_orientation[3] = q.z();
}

double millisecondsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// One more frame that took `elapsed_ms` to make: running mean and max of its stream.
void countFrame(double elapsed_ms, double& mean_ms, double& max_ms, std::int64_t& frames) {
  mean_ms = (mean_ms * static_cast<double>(frames) + elapsed_ms) / static_cast<double>(frames + 1);
  max_ms = std::max(max_ms, elapsed_ms);
  ++frames;
}

// Next frame time after `now` for a stream of period `period`; counts skipped periods.
void advanceSchedule(double now, double period, double* next, std::int64_t* skipped) {
  *next += period;
  if (*next <= now) {
    const double behind = std::floor((now - *next) / period) + 1.0;
    *skipped += static_cast<std::int64_t>(behind);
    *next += behind * period;
  }
}

}  // namespace

// Everything the thread owns; created on the thread (the renderer's workers inherit its niceness).
struct SensorThread::State {
  std::unique_ptr<TissueContact> tissue;
  std::unique_ptr<UltrasoundSimulator> ultrasound;
  std::unique_ptr<RgbdCamera> camera;
  TissueContactState contact;
  UltrasoundFrame us_frame;
  RgbdFrame rgbd_frame;
  robdvt_lcm::us_frame_t us_message;
  robdvt_lcm::rgbd_frame_t rgbd_message;
  std::int64_t pending_request = -1;  // latest unanswered request id
  mutable std::mutex counters_mutex;  // guards counters (the thread updates, others read)
  SensorCounters counters;
};

SensorThread::SensorThread(ControlLoop& loop, const Phantom& phantom, const SensorThreadOptions& options)
    : samples_(loop.attachOutput()),
      phantom_(phantom),
      options_(options),
      lcm_(std::make_unique<lcm::LCM>(options.lcm_url)),
      state_(std::make_unique<State>()) {
  if (!lcm_->good()) {
    throw std::runtime_error("sensors: cannot open LCM provider '" +
                             (options.lcm_url.empty() ? std::string("default") : options.lcm_url) + "'");
  }
  if (!(options.us_rate >= 0.0) || !(options.rgbd_rate >= 0.0)) {
    throw std::invalid_argument("sensors: us_rate and rgbd_rate must be ≥ 0 Hz");
  }
  lcm_->subscribe(kCameraRequestChannel, &SensorThread::onCameraRequest, this);
}

SensorThread::~SensorThread() { stop(); }

void SensorThread::start() {
  if (running_.exchange(true)) return;
  std::promise<void> ready;
  std::future<void> started = ready.get_future();
  thread_ = std::thread([this, &ready] {
    try {
      // Best effort, below the tick: SCHED_IDLE is preempted at once by any waking normal thread;
      // SCHED_BATCH + nice only loses weight (a running batch thread may keep the CPU for a
      // scheduler slice, ~1–3 ms, before the tick's thread gets it).
      if (options_.lockstep == nullptr) {
        const sched_param param{};
        pthread_setschedparam(pthread_self(), options_.idle_scheduling ? SCHED_IDLE : SCHED_BATCH, &param);
        if (!options_.idle_scheduling && options_.nice != 0) {
          setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), options_.nice);
        }
      }
      state_->tissue = std::make_unique<TissueContact>(phantom_, probeContactParams(phantom_));
      state_->ultrasound = std::make_unique<UltrasoundSimulator>(
          phantom_, *state_->tissue, ultrasoundGeometry(phantom_.spec()), options_.us_params);
      if (options_.rgbd) {
        try {
          state_->camera = std::make_unique<RgbdCamera>(phantom_, options_.camera);
        } catch (const std::exception& error) {  // e.g. no OSMesa: ultrasound still runs
          std::fprintf(stderr, "robdvt_controller: sensors: no RGBD camera (%s); CAMERA_RGBD off\n",
                       error.what());
        }
      }
      ready.set_value();
    } catch (...) {
      ready.set_exception(std::current_exception());
      return;
    }
    run();
  });
  try {
    started.get();
  } catch (...) {
    thread_.join();
    running_ = false;
    throw;
  }
}

void SensorThread::stop() {
  if (!running_.exchange(false)) return;
  if (thread_.joinable()) thread_.join();
}

SensorCounters SensorThread::counters() const {
  std::lock_guard<std::mutex> lock(state_->counters_mutex);
  return state_->counters;
}

std::string SensorThread::summaryJson() const {
  const SensorCounters c = counters();
  std::ostringstream json;
  json << "{\"us_frames\": " << c.us_frames << ", \"us_skipped\": " << c.us_skipped
       << ", \"us_compute_ms\": {\"mean\": " << c.us_compute_mean_ms << ", \"max\": " << c.us_compute_max_ms
       << "}, \"rgbd_frames\": " << c.rgbd_frames << ", \"rgbd_requests\": " << c.rgbd_requests
       << ", \"rgbd_skipped\": " << c.rgbd_skipped
       << ", \"rejected_requests\": " << c.rejected_requests << ", \"rgbd_camera\": "
       << (state_->camera ? "true" : "false") << ", \"rgbd_compute_ms\": {\"mean\": "
       << c.rgbd_compute_mean_ms << ", \"max\": " << c.rgbd_compute_max_ms << "}}";
  return json.str();
}

void SensorThread::onCameraRequest(const lcm::ReceiveBuffer* buffer, const std::string& channel) {
  robdvt_lcm::camera_request_t request{};
  if (const auto problem = decodeLcmMessage(buffer->data, buffer->data_size, request,
                                            "robdvt_lcm.camera_request_t")) {
    std::fprintf(stderr, "robdvt_controller: dropped %s message: %s\n", channel.c_str(),
                 problem->c_str());
    std::lock_guard<std::mutex> lock(state_->counters_mutex);
    ++state_->counters.rejected_requests;
    return;
  }
  state_->pending_request = request.request_id;
  std::lock_guard<std::mutex> lock(state_->counters_mutex);
  ++state_->counters.rgbd_requests;
}

void SensorThread::run() {
  TickSample sample, newest;
  bool have_sample = false;
  double next_us = 0.0, next_rgbd = 0.0;
  bool scheduled = false;
  LockstepGate* const lockstep = options_.lockstep;
  // The US frame due at next_us, made from `tick` if its time has come.
  const auto ultrasound = [&](const TickSample& tick) {
    const double now = tick.state.time;
    if (!scheduled) {
      next_us = next_rgbd = now;
      scheduled = true;
      if (lockstep != nullptr) lockstep->noteUsFrameDue(0, next_us);
    }
    if (options_.us_rate <= 0.0 || now < next_us) return;
    const std::int64_t index = publishUltrasound(tick);
    {
      std::lock_guard<std::mutex> lock(state_->counters_mutex);
      advanceSchedule(now, 1.0 / options_.us_rate, &next_us, &state_->counters.us_skipped);
    }
    if (lockstep != nullptr) {
      lockstep->noteUsFramePublished(index, now);
      lockstep->noteUsFrameDue(index + 1, next_us);
    }
  };
  auto idle = std::chrono::microseconds(50);  // lockstep: the pause while no tick arrives
  while (running_.load()) {
    bool fresh = false;
    while (samples_.tryPop(sample)) {
      if (lockstep != nullptr) ultrasound(sample);  // every tick in order: frames on schedule
      newest = sample;
      fresh = true;
    }
    if (fresh) {
      const double now = newest.state.time;
      have_sample = true;
      if (lockstep == nullptr) ultrasound(newest);  // the newest snapshot only
      const bool periodic = options_.rgbd_rate > 0.0 && now >= next_rgbd;
      if (state_->camera && (periodic || state_->pending_request >= 0)) {
        const std::int64_t request = state_->pending_request;
        state_->pending_request = -1;
        publishRgbd(newest, request);
        if (periodic) {
          std::lock_guard<std::mutex> lock(state_->counters_mutex);
          advanceSchedule(newest.state.time, 1.0 / options_.rgbd_rate, &next_rgbd,
                          &state_->counters.rgbd_skipped);
        }
      }
    }
    if (lockstep != nullptr && have_sample) {
      // The loop may soon wait for this thread's next frame: poll closely while ticks come,
      // backing off to 1 ms while the loop itself waits (for the segmenter or the commander).
      idle = fresh ? std::chrono::microseconds(50) : std::min(2 * idle, std::chrono::microseconds(1000));
      if (lcm_->handleTimeout(0) == 0 && !fresh) std::this_thread::sleep_for(idle);
    } else {
      lcm_->handleTimeout(have_sample ? 1 : 5);
    }
  }
}

std::int64_t SensorThread::publishUltrasound(const TickSample& sample) {
  const Clock::time_point start = Clock::now();
  State& s = *state_;
  const PhantomPose phantom{sample.truth.phantom_pose, sample.truth.phantom_twist};
  s.tissue->compute(sample.pose.position, sample.pose.orientation.toRotationMatrix(), sample.twist,
                    phantom, s.contact);
  s.ultrasound->simulate(sample.pose, phantom.T_B_A, s.contact, s.us_frame, sample.state.time);

  robdvt_lcm::us_frame_t& m = s.us_message;
  const UltrasoundGeometry& g = s.ultrasound->geometry();
  m.utime = toMicroseconds(sample.state.time);
  {
    std::lock_guard<std::mutex> lock(s.counters_mutex);
    m.index = s.counters.us_frames;
  }
  m.width = g.width;
  m.height = g.height;
  m.footprint = g.footprint;
  m.depth = g.depth;
  copyPose(sample.pose.position, sample.pose.orientation, m.position, m.orientation);
  // The force the probe presses along +z_P at acquisition (what a perfect tared F/T reads,
  // viscoelastic part included), not the stateless contact's: the image's deformation
  // follows the indentation, the frame's force what the probe feels.
  m.force = std::max(0.0, sample.truth.contact_force);
  m.in_contact = s.us_frame.in_contact;
  m.image_size = static_cast<std::int32_t>(s.us_frame.image.size());
  m.image.assign(s.us_frame.image.begin(), s.us_frame.image.end());
  m.answer_awaited = options_.lockstep != nullptr;
  lcm_->publish(kUsFrameChannel, &m);

  const double elapsed = millisecondsSince(start);
  std::lock_guard<std::mutex> lock(s.counters_mutex);
  SensorCounters& c = s.counters;
  countFrame(elapsed, c.us_compute_mean_ms, c.us_compute_max_ms, c.us_frames);
  return m.index;
}

void SensorThread::publishRgbd(const TickSample& sample, std::int64_t request_id) {
  const Clock::time_point start = Clock::now();
  State& s = *state_;
  s.camera->capture(sample.state.q, sample.truth.phantom_pose, s.rgbd_frame);
  const RgbdFrame& f = s.rgbd_frame;

  robdvt_lcm::rgbd_frame_t& m = s.rgbd_message;
  m.utime = toMicroseconds(sample.state.time);
  {
    std::lock_guard<std::mutex> lock(s.counters_mutex);
    m.index = s.counters.rgbd_frames;
  }
  m.request_id = request_id;
  m.width = f.intrinsics.width;
  m.height = f.intrinsics.height;
  m.fx = f.intrinsics.fx;
  m.fy = f.intrinsics.fy;
  m.cx = f.intrinsics.cx;
  m.cy = f.intrinsics.cy;
  copyPose(f.T_B_C_calibrated.translation(), Eigen::Quaterniond(f.T_B_C_calibrated.linear()).normalized(),
           m.position, m.orientation);
  m.depth_unit = RgbdCamera::kDepthUnit;
  m.rgb_size = static_cast<std::int32_t>(f.rgb.data.size());
  m.rgb.assign(f.rgb.data.begin(), f.rgb.data.end());
  m.depth_size = static_cast<std::int32_t>(f.depth.size());
  m.depth.resize(f.depth.size());
  for (std::size_t i = 0; i < f.depth.size(); ++i) {
    m.depth[i] = static_cast<std::int16_t>(std::min<std::uint16_t>(f.depth[i], 32767));
  }
  lcm_->publish(kCameraRgbdChannel, &m);

  const double elapsed = millisecondsSince(start);
  std::lock_guard<std::mutex> lock(s.counters_mutex);
  SensorCounters& c = s.counters;
  countFrame(elapsed, c.rgbd_compute_mean_ms, c.rgbd_compute_max_ms, c.rgbd_frames);
}

}  // namespace robdvt
