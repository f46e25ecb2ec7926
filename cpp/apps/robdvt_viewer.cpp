// robdvt_viewer: a window a person can push. The MuJoCo scene of a phantom (its own copy of the
// world, posed from ROBOT_STATE's joint positions), the controller's s, f_d, f, mode and pedal,
// and the live B-mode image (US_FRAME) with the segmented vein (VESSEL_OBS) drawn over it.
//
//   robdvt_viewer --phantom FILE [--config FILE] [--lcm-url URL] [--session-key FILE]
//                 [--width W] [--height H] [--screenshot FILE.ppm --screenshot-after S]
//                 [--duration S]
//
// Mouse: press the left button on the probe handle (the window's centre: the camera follows the
// handle) and drag; the handle is pulled towards the dragged point by a 300 N/m spring,
// published as SIM_OPERATOR_WRENCH (wrench_t, B, at the handle site) at 100 Hz with a 0.1 s
// hold, the same path as the simulated clinician, signed with the session's key
// (--session-key FILE, else $ROBDVT_SESSION_KEY: the controller's; lcm/message_auth.h);
// releasing the button lets go (over 0.3 s).
// Pedal up, the drag is in the camera's plane (left–right is along the path: Eq. 7 moves s), at
// most 10 N. Pedal held, the drag presses into the skin: down the window is along the probe
// axis n_z (ROBOT_STATE's orientation), pressing in, up lifts; at most the fixture's
// force_force_limit (config virtual_fixture, 4 N: Eq. 8 reads no more, a harder push would only
// press the tissue against the controller). A press changes f_d at up to 5 N/s within
// [f_min, f_max]. Switching the pedal mid-drag starts the drag afresh from where the pointer is.
// Space bar held = pedal pressed (PEDAL, pedal_t, on change and at 10 Hz). Esc or the window's
// close button quits. Decoding every channel cannot throw (lcm/client_decode.h); malformed
// messages are dropped and counted in the summary printed at exit (one JSON line).
#include <GLFW/glfw3.h>
#include <lcm/lcm-cpp.hpp>
#include <mujoco/mujoco.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "robdvt/core/data_paths.h"
#include "robdvt/lcm/channels.h"
#include "robdvt/lcm/client_decode.h"
#include "robdvt/lcm/message_auth.h"
#include "robdvt/loop/controller_config.h"
#include "robdvt/sim/mujoco_world.h"
#include "robdvt/sim/phantom_spec.h"
#include "robdvt_lcm/pedal_t.hpp"
#include "robdvt_lcm/wrench_t.hpp"

namespace {

constexpr double kGrabRadiusPx = 40.0;     // a press this close to the handle's centre grabs it
constexpr double kSpringStiffness = 300.0;  // N/m from the handle to the dragged point
constexpr double kMaxHandForce = 10.0;     // N
constexpr double kLetGoTime = 0.3;         // s over which a released hand's force ramps to zero
constexpr double kWrenchPeriod = 0.01;     // s of wall clock (100 Hz)
constexpr double kWrenchHold = 0.1;        // s of robot time each wrench applies
constexpr double kPedalPeriod = 0.1;       // s of wall clock
constexpr double kFramePeriod = 1.0 / 30;  // s between renders

struct Options {
  std::string phantom;
  std::string config = robdvt::dataPath("config/controller.yaml");
  std::string lcm_url;
  std::string session_key;  // empty: $ROBDVT_SESSION_KEY
  int width = 1024;
  int height = 768;
  std::string screenshot;
  double screenshot_after = 3.0;
  double duration = 0.0;  // 0: until closed
};

[[noreturn]] void usageError(const std::string& problem) {
  std::cerr << "robdvt_viewer: " << problem << "\n"
            << "usage: robdvt_viewer --phantom FILE [--config FILE] [--lcm-url URL]\n"
               "                     [--session-key FILE] [--width W] [--height H]\n"
               "                     [--screenshot FILE.ppm --screenshot-after S] [--duration S]\n";
  std::exit(2);
}

double positiveNumber(const std::string& option, const char* text) {
  char* end = nullptr;
  const double value = std::strtod(text, &end);
  if (end == text || *end != '\0' || !std::isfinite(value) || value <= 0.0) {
    usageError(option + ": expected a positive number, got '" + text + "'");
  }
  return value;
}

Options parseOptions(int argc, char** argv) {
  Options options;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (i + 1 >= argc) usageError(arg + ": missing value (or unknown option)");
    const char* value = argv[++i];
    if (arg == "--phantom") {
      options.phantom = value;
    } else if (arg == "--config") {
      options.config = value;
    } else if (arg == "--lcm-url") {
      options.lcm_url = value;
    } else if (arg == "--session-key") {
      options.session_key = value;
    } else if (arg == "--width") {
      options.width = static_cast<int>(positiveNumber(arg, value));
    } else if (arg == "--height") {
      options.height = static_cast<int>(positiveNumber(arg, value));
    } else if (arg == "--screenshot") {
      options.screenshot = value;
    } else if (arg == "--screenshot-after") {
      options.screenshot_after = positiveNumber(arg, value);
    } else if (arg == "--duration") {
      options.duration = positiveNumber(arg, value);
    } else {
      usageError("unknown option " + arg);
    }
  }
  if (options.phantom.empty()) usageError("--phantom FILE is required");
  return options;
}

// The newest message of each channel the viewer shows, and the counts.
struct Inputs {
  std::optional<robdvt_lcm::robot_state_t> state;
  std::optional<robdvt_lcm::controller_status_t> status;
  std::optional<robdvt_lcm::us_frame_t> frame;
  std::optional<robdvt_lcm::vessel_obs_t> vessel;
  long received = 0;
  long dropped = 0;
  bool state_changed = false;

  template <typename Message, typename Decode>
  void take(const lcm::ReceiveBuffer* buffer, const std::string& channel, Decode decode,
            std::optional<Message>& slot) {
    Message message;
    if (auto problem = decode(buffer->data, buffer->data_size, message)) {
      if (++dropped <= 5) std::cerr << "robdvt_viewer: " << channel << " dropped: " << *problem << "\n";
      return;
    }
    ++received;
    slot = std::move(message);
  }
  void onState(const lcm::ReceiveBuffer* b, const std::string& c) {
    take(b, c, robdvt::decodeRobotState, state);
    state_changed = true;
  }
  void onStatus(const lcm::ReceiveBuffer* b, const std::string& c) {
    take(b, c, robdvt::decodeControllerStatus, status);
  }
  void onFrame(const lcm::ReceiveBuffer* b, const std::string& c) {
    take(b, c, robdvt::decodeUsFrame, frame);
  }
  void onVessel(const lcm::ReceiveBuffer* b, const std::string& c) {
    take(b, c, robdvt::decodeVesselObs, vessel);
  }
};

// The mouse and keyboard, as GLFW reports them.
struct Hand {
  bool grabbed = false;
  double press_x = 0, press_y = 0, x = 0, y = 0;
  mjtNum grab_point[3] = {0, 0, 0};   // the handle site when grabbed, B
  mjtNum right[3] = {0, 0, 0};        // the camera's right and up when grabbed, B
  mjtNum up[3] = {0, 0, 0};
  mjtNum metres_per_pixel = 0;
  bool pedal = false;
  bool pressing = false;              // the drag started with the pedal held: along the probe axis
  bool quit = false;
};

Hand* g_hand = nullptr;

// SIM_OPERATOR_WRENCH and PEDAL at their own rates on a thread of their own, whatever the render
// rate (software OpenGL can take 100 ms a frame): the window posts the hand, this publishes it,
// stamped with the newest ROBOT_STATE's robot time that this thread receives itself (a wrench
// applies for its hold after that stamp).
class HandPublisher {
 public:
  HandPublisher(const std::string& url, const robdvt::SessionKey& key) : lcm_(url), signer_(key) {
    if (!lcm_.good()) throw std::runtime_error("LCM: cannot open '" + url + "' to publish");
    lcm_.subscribe(robdvt::kRobotStateChannel, &HandPublisher::onState, this);
    thread_ = std::thread([this] { run(); });
  }
  ~HandPublisher() {
    stop_ = true;
    thread_.join();
  }
  // The hand now: force (N, B) while grabbed, and the pedal.
  void post(const mjtNum force[3], bool grabbed, bool pedal) {
    std::lock_guard<std::mutex> lock(mutex_);
    for (int k = 0; k < 3; ++k) force_[k] = force[k];
    grabbed_ = grabbed;
    pedal_ = pedal;
  }
  long wrenches() const { return wrenches_; }
  long pedals() const { return pedals_; }

 private:
  void onState(const lcm::ReceiveBuffer* buffer, const std::string&) {
    robdvt_lcm::robot_state_t state;
    if (!robdvt::decodeRobotState(buffer->data, buffer->data_size, state)) utime_ = state.utime;
  }

  void run() {
    using Clock = std::chrono::steady_clock;
    Clock::time_point last_pedal{}, last_wrench{};
    bool was_grabbed = false, pedal_sent = false;
    while (!stop_) {
      lcm_.handleTimeout(2);
      const Clock::time_point now = Clock::now();
      robdvt_lcm::wrench_t wrench{};
      bool grabbed, pedal;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        for (int k = 0; k < 3; ++k) wrench.force[k] = force_[k];
        grabbed = grabbed_ && utime_ > 0;
        pedal = pedal_;
      }
      wrench.utime = utime_;
      // A released hand lets go over kLetGoTime (a person's does; a step would jolt the probe).
      if (grabbed) {
        for (int k = 0; k < 3; ++k) last_force_[k] = wrench.force[k];
        released_at_ = now;
      }
      const double letting_go = std::chrono::duration<double>(now - released_at_).count();
      if (!grabbed && was_grabbed) {
        const double share = std::max(0.0, 1.0 - letting_go / kLetGoTime);
        for (int k = 0; k < 3; ++k) wrench.force[k] = share * last_force_[k];
      }
      const bool letting = was_grabbed && !grabbed && letting_go < kLetGoTime;
      const bool due = now - last_wrench >= std::chrono::duration<double>(kWrenchPeriod);
      if (((grabbed || letting) && due) || (was_grabbed && !grabbed && !letting)) {
        wrench.hold = (grabbed || letting) ? kWrenchHold : 0.0;  // hold 0: let go at once
        const auto signed_wrench = signer_.encodeSigned(robdvt::kSimOperatorWrenchChannel, wrench);
        lcm_.publish(robdvt::kSimOperatorWrenchChannel, signed_wrench.data(),
                     static_cast<unsigned int>(signed_wrench.size()));
        ++wrenches_;
        last_wrench = now;
        was_grabbed = grabbed || letting;
      }
      if (pedal != pedal_sent || now - last_pedal >= std::chrono::duration<double>(kPedalPeriod)) {
        robdvt_lcm::pedal_t message{};
        message.utime = std::chrono::duration_cast<std::chrono::microseconds>(
                            std::chrono::system_clock::now().time_since_epoch()).count();
        message.pressed = pedal;
        const auto signed_pedal = signer_.encodeSigned(robdvt::kPedalChannel, message);
        lcm_.publish(robdvt::kPedalChannel, signed_pedal.data(),
                     static_cast<unsigned int>(signed_pedal.size()));
        ++pedals_;
        pedal_sent = pedal;
        last_pedal = now;
      }
    }
  }

  lcm::LCM lcm_;
  robdvt::MessageSigner signer_;  // this thread's only
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::mutex mutex_;
  double force_[3] = {0, 0, 0};
  bool grabbed_ = false, pedal_ = false;
  std::int64_t utime_ = 0;  // this thread's only, as the two below
  double last_force_[3] = {0, 0, 0};
  std::chrono::steady_clock::time_point released_at_{};
  std::atomic<long> wrenches_{0}, pedals_{0};
};

// Greyscale B-mode to RGB, flipped for glDrawPixels (row 0 at the bottom), with the vein's
// centroid and an equal-area circle in green.
std::vector<unsigned char> ultrasoundImage(const robdvt_lcm::us_frame_t& frame,
                                           const robdvt_lcm::vessel_obs_t* vessel) {
  const int w = frame.width, h = frame.height;
  std::vector<unsigned char> rgb(static_cast<std::size_t>(w) * h * 3);
  for (int r = 0; r < h; ++r) {
    for (int c = 0; c < w; ++c) {
      const unsigned char v = frame.image[static_cast<std::size_t>(r) * w + c];
      unsigned char* p = &rgb[(static_cast<std::size_t>(h - 1 - r) * w + c) * 3];
      p[0] = p[1] = p[2] = v;
    }
  }
  if (vessel && vessel->found && vessel->frame_index <= frame.index) {
    const double mm_per_col = frame.footprint * 1e3 / w, mm_per_row = frame.depth * 1e3 / h;
    const double radius_mm = std::sqrt(std::max(vessel->lumen_area_mm2, 0.0) / M_PI);
    for (int k = 0; k < 360; ++k) {
      const double a = k * M_PI / 180.0;
      for (double grow : {0.0, 0.5}) {
        const int r = static_cast<int>(std::lround(vessel->centroid_px[0] +
                                                   (radius_mm / mm_per_row + grow) * std::sin(a)));
        const int c = static_cast<int>(std::lround(vessel->centroid_px[1] +
                                                   (radius_mm / mm_per_col + grow) * std::cos(a)));
        if (r < 0 || r >= h || c < 0 || c >= w) continue;
        unsigned char* p = &rgb[(static_cast<std::size_t>(h - 1 - r) * w + c) * 3];
        p[0] = 40, p[1] = 255, p[2] = 40;
      }
    }
  }
  return rgb;
}

void writePpm(const std::string& path, int width, int height, const std::vector<unsigned char>& rgb) {
  std::ofstream file(path, std::ios::binary);
  if (!file) throw std::runtime_error(path + ": cannot write the screenshot");
  file << "P6\n" << width << " " << height << "\n255\n";
  for (int r = height - 1; r >= 0; --r) {
    file.write(reinterpret_cast<const char*>(&rgb[static_cast<std::size_t>(r) * width * 3]), width * 3);
  }
}

}  // namespace

int main(int argc, char** argv) {
  const Options options = parseOptions(argc, argv);
  const std::string key_path = robdvt::sessionKeyPath(options.session_key);
  if (key_path.empty()) {
    usageError("no session key: give --session-key FILE or set ROBDVT_SESSION_KEY (the "
               "controller's, which the hand and pedal are signed with)");
  }
  const auto key = robdvt::readSessionKeyFile(key_path);
  if (const auto* problem = std::get_if<std::string>(&key)) usageError(*problem);
  try {
    // The most a press along the probe axis reads in Eq. 8 (the fixture's c_z), N.
    const double press_limit =
        robdvt::loadControllerConfig(options.config).interact.fixture.force_force_limit;
    robdvt::MujocoWorld world(robdvt::loadPhantomSpec(options.phantom));
    const mjModel* model = world.model();
    mjData* data = mj_makeData(model);  // the viewer's own pose of the world
    const int handle_site = mj_name2id(model, mjOBJ_SITE, "handle_site");
    if (handle_site < 0) throw std::runtime_error("the world has no handle_site");
    int qpos_address[robdvt::kDof];
    for (int j = 0; j < robdvt::kDof; ++j) {
      const std::string name = "panda_joint" + std::to_string(j + 1);
      const int joint = mj_name2id(model, mjOBJ_JOINT, name.c_str());
      if (joint < 0) throw std::runtime_error("the world has no joint " + name);
      qpos_address[j] = model->jnt_qposadr[joint];
    }
    mj_kinematics(model, data);

    lcm::LCM lc(options.lcm_url);
    if (!lc.good()) throw std::runtime_error("LCM: cannot open '" + options.lcm_url + "'");
    Inputs inputs;
    lc.subscribe(robdvt::kRobotStateChannel, &Inputs::onState, &inputs);
    lc.subscribe(robdvt::kControllerStatusChannel, &Inputs::onStatus, &inputs);
    lc.subscribe(robdvt::kUsFrameChannel, &Inputs::onFrame, &inputs);
    lc.subscribe(robdvt::kVesselObsChannel, &Inputs::onVessel, &inputs);

    if (!glfwInit()) throw std::runtime_error("GLFW: cannot initialise (no display?)");
    glfwWindowHint(GLFW_SAMPLES, 4);
    GLFWwindow* window = glfwCreateWindow(options.width, options.height, "robdvt viewer", nullptr, nullptr);
    if (!window) throw std::runtime_error("GLFW: cannot open a window");
    glfwMakeContextCurrent(window);
    glfwSwapInterval(0);

    Hand hand;
    g_hand = &hand;
    glfwGetCursorPos(window, &hand.x, &hand.y);
    glfwSetMouseButtonCallback(window, [](GLFWwindow* w, int button, int action, int) {
      if (button != GLFW_MOUSE_BUTTON_LEFT) return;
      // Where the pointer was when the button went, from the motion events before it (the
      // pointer may have moved on by the time a slow frame polls the events).
      const double x = g_hand->x, y = g_hand->y;
      int width, height;
      glfwGetWindowSize(w, &width, &height);
      if (action == GLFW_PRESS && std::hypot(x - 0.5 * width, y - 0.5 * height) <= kGrabRadiusPx) {
        g_hand->grabbed = true;
        g_hand->pressing = g_hand->pedal;
        g_hand->press_x = x;
        g_hand->press_y = y;
        g_hand->metres_per_pixel = -1;  // set from the camera at the next frame
      } else if (action == GLFW_RELEASE) {
        g_hand->grabbed = false;
      }
    });
    glfwSetCursorPosCallback(window, [](GLFWwindow*, double x, double y) {
      g_hand->x = x;
      g_hand->y = y;
    });
    glfwSetKeyCallback(window, [](GLFWwindow*, int key, int, int action, int) {
      if (key == GLFW_KEY_SPACE && action != GLFW_REPEAT) g_hand->pedal = action == GLFW_PRESS;
      if (key == GLFW_KEY_ESCAPE && action == GLFW_PRESS) g_hand->quit = true;
    });

    mjvCamera camera;
    mjvOption vopt;
    mjvScene scene;
    mjrContext context;
    mjv_defaultCamera(&camera);
    mjv_defaultOption(&vopt);
    mjv_defaultScene(&scene);
    mjr_defaultContext(&context);
    mjv_makeScene(model, &scene, 2000);
    mjr_makeContext(model, &context, mjFONTSCALE_150);
    camera.type = mjCAMERA_FREE;
    camera.distance = 0.9;
    camera.elevation = -30;

    using Clock = std::chrono::steady_clock;
    const Clock::time_point started = Clock::now();
    auto seconds = [&] { return std::chrono::duration<double>(Clock::now() - started).count(); };
    double last_frame = -1;
    bool screenshot_written = false;
    HandPublisher publisher(options.lcm_url, std::get<robdvt::SessionKey>(key));
    double max_hand_force = 0;
    mjtNum force[3] = {0, 0, 0};

    while (!glfwWindowShouldClose(window) && !hand.quit &&
           (options.duration <= 0 || seconds() < options.duration)) {
      while (lc.handleTimeout(0) > 0) {
      }
      glfwPollEvents();
      const double now = seconds();
      if (inputs.state_changed && inputs.state) {
        for (int j = 0; j < robdvt::kDof; ++j) data->qpos[qpos_address[j]] = inputs.state->q[j];
        mj_kinematics(model, data);
        inputs.state_changed = false;
      }
      const mjtNum* site = data->site_xpos + 3 * handle_site;
      // The hand: a spring from the handle site to the grabbed point moved by the mouse.
      if (hand.grabbed && hand.metres_per_pixel < 0) {
        mju_copy3(hand.grab_point, site);
        mjtNum forward[3], world_up[3] = {0, 0, 1};
        const double az = camera.azimuth * M_PI / 180, el = camera.elevation * M_PI / 180;
        forward[0] = std::cos(el) * std::cos(az);
        forward[1] = std::cos(el) * std::sin(az);
        forward[2] = std::sin(el);
        mju_cross(hand.right, forward, world_up);
        mju_normalize3(hand.right);
        mju_cross(hand.up, hand.right, forward);
        mju_normalize3(hand.up);
        int width, height;
        glfwGetWindowSize(window, &width, &height);
        hand.metres_per_pixel =
            2.0 * camera.distance * std::tan(0.5 * model->vis.global.fovy * M_PI / 180) / height;
      }
      if (hand.grabbed && hand.pressing != hand.pedal) {
        // The pedal changed mid-drag: the drag starts afresh where the pointer is.
        hand.pressing = hand.pedal;
        hand.press_x = hand.x;
        hand.press_y = hand.y;
        mju_copy3(hand.grab_point, site);
      }
      if (hand.grabbed && hand.pressing && inputs.state) {
        // Down the window presses along the probe axis n_z (into the skin), at most c_z.
        const double* q = inputs.state->orientation;  // w x y z
        const mjtNum axis[3] = {2 * (q[1] * q[3] + q[0] * q[2]), 2 * (q[2] * q[3] - q[0] * q[1]),
                                1 - 2 * (q[1] * q[1] + q[2] * q[2])};
        mjtNum offset[3];
        mju_sub3(offset, hand.grab_point, site);
        const mjtNum press = std::clamp<mjtNum>(
            kSpringStiffness * (hand.metres_per_pixel * (hand.y - hand.press_y) + mju_dot3(offset, axis)),
            -press_limit, press_limit);
        mju_scl3(force, axis, press);
        max_hand_force = std::max<double>(max_hand_force, std::abs(press));
      } else if (hand.grabbed) {
        for (int k = 0; k < 3; ++k) {
          const mjtNum target = hand.grab_point[k] +
                                hand.metres_per_pixel * ((hand.x - hand.press_x) * hand.right[k] -
                                                         (hand.y - hand.press_y) * hand.up[k]);
          force[k] = kSpringStiffness * (target - site[k]);
        }
        const mjtNum norm = mju_norm3(force);
        if (norm > kMaxHandForce) mju_scl3(force, force, kMaxHandForce / norm);
        max_hand_force = std::max<double>(max_hand_force, std::min<mjtNum>(norm, kMaxHandForce));
      } else {
        mju_zero3(force);
      }
      publisher.post(force, hand.grabbed, hand.pedal);
      if (now - last_frame < kFramePeriod) {
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
        continue;
      }
      last_frame = now;
      // The camera looks at the handle from the side of the probe (its y axis), so that a drag
      // left or right is along the probe's x axis, the path's tangent.
      mju_copy3(camera.lookat, site);
      if (inputs.state && !hand.grabbed) {
        const double* q = inputs.state->orientation;  // w x y z
        const double y_x = 2 * (q[1] * q[2] - q[0] * q[3]), y_y = 1 - 2 * (q[1] * q[1] + q[3] * q[3]);
        camera.azimuth = std::atan2(y_y, y_x) * 180 / M_PI;
      }
      mjrRect viewport = {0, 0, 0, 0};
      glfwGetFramebufferSize(window, &viewport.width, &viewport.height);
      mjv_updateScene(model, data, &vopt, nullptr, &camera, mjCAT_ALL, &scene);
      mjr_render(viewport, &scene, &context);

      char text[512];
      if (inputs.status) {
        const auto& s = *inputs.status;
        std::snprintf(text, sizeof text,
                      "%s %s\ns %.3f\nf_d %.2f N\nf %.2f N\npedal %s\nhand %.1f N%s", s.mode.c_str(),
                      s.phase.c_str(), s.s, s.f_d, s.f, s.pedal_pressed ? "held" : "up",
                      mju_norm3(force),
                      hand.grabbed ? (hand.pressing ? " (pressing)" : " (dragging)") : "");
      } else {
        std::snprintf(text, sizeof text, "waiting for CONTROLLER_STATUS");
      }
      mjr_overlay(mjFONT_NORMAL, mjGRID_TOPLEFT, viewport, text, nullptr, &context);
      if (inputs.frame && inputs.frame->width > 0 && inputs.frame->height > 0) {
        const auto& frame = *inputs.frame;
        std::vector<unsigned char> rgb =
            ultrasoundImage(frame, inputs.vessel ? &*inputs.vessel : nullptr);
        const mjrRect where = {viewport.width - frame.width - 10, 10, frame.width, frame.height};
        mjr_drawPixels(rgb.data(), nullptr, where, &context);
        const std::string label = inputs.vessel ? ("vein " + inputs.vessel->lumen_state) : "B-mode";
        const mjrRect caption = {where.left, where.bottom + where.height, where.width, 30};
        mjr_overlay(mjFONT_NORMAL, mjGRID_BOTTOMLEFT, caption, label.c_str(), nullptr, &context);
      }
      if (!options.screenshot.empty() && !screenshot_written && now >= options.screenshot_after) {
        std::vector<unsigned char> rgb(static_cast<std::size_t>(viewport.width) * viewport.height * 3);
        mjr_readPixels(rgb.data(), nullptr, viewport, &context);
        writePpm(options.screenshot, viewport.width, viewport.height, rgb);
        screenshot_written = true;
      }
      glfwSwapBuffers(window);
    }
    std::printf("{\"received\": %ld, \"dropped\": %ld, \"wrenches\": %ld, \"pedals\": %ld, "
                "\"max_hand_force_n\": %.3f, \"screenshot\": %s}\n",
                inputs.received, inputs.dropped, publisher.wrenches(), publisher.pedals(), max_hand_force,
                screenshot_written ? "true" : "false");
    mjv_freeScene(&scene);
    mjr_freeContext(&context);
    mj_deleteData(data);
    glfwDestroyWindow(window);
    glfwTerminate();
    return 0;
  } catch (const std::exception& error) {
    std::cerr << "robdvt_viewer: error: " << error.what() << "\n";
    return 1;
  }
}
