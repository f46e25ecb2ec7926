// Simulated eye-in-hand RGBD camera (D435-like): MuJoCo's offscreen renderer (OSMesa) of the
// MJCF camera `wrist_camera`, depth with Gaussian noise of the phantom spec's sensors.depth_noise
// (1σ, m) quantised to 1 mm, RGB as rendered (the stickers are geoms of the scene), and the
// camera pose both as it truly is and as the pipeline's hand-eye calibration believes it to be.
//
// Frames: C is the optical frame (x right, y down, z forward; OffscreenRenderer's convention),
// which coincides with the site `camera_optical`. T_B_C_true comes from MuJoCo's camera pose in
// the data it renders. The calibration error is a fixed rigid transform ΔT = T_{C_true C_cal},
// seeded from the phantom's seed: a rotation of exactly hand_eye_error.rotation_deg about a random
// axis and a translation of exactly hand_eye_error.translation (m) in a random direction, so
//   T_B_C_calibrated = T_B_C_true · ΔT
// (equivalently T_F_C_cal = T_F_C_true · ΔT for the flange F). Only T_B_C_calibrated is published.
//
// Depth image: uint16 depth units of kDepthUnit m along the optical axis, 0 = no return (nothing
// rendered there). Images are row-major, top row first.
//
// Render model: the camera renders its own copy of the world's scene (MujocoWorld::sceneXml of the
// same phantom and robot), so it never touches the controller's mjModel/mjData, with the phantom
// heightfield at `heightfield_cell` (2 mm: the piecewise-linear skin is within 0.01 mm of the
// analytic surface on the ~47 mm-radius arm) and, by default, no shadow pass — together ~3× faster
// than rendering the world's 1 mm scene with shadows.
//
// Threads and real time: not real-time safe (a 640×480 capture is tens of ms of software
// rendering plus noise); call from a sensor thread. One capture at a time per camera; the renderer
// makes its OSMesa context current only during a call. Noise is drawn from a counter-based
// generator (seed, capture index, pixel), so a capture is reproducible from the seed.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <mujoco/mujoco.h>

#include "robdvt/core/types.h"
#include "robdvt/robot/kdl_model.h"
#include "robdvt/sim/mujoco_world.h"
#include "robdvt/sim/offscreen_renderer.h"
#include "robdvt/sim/phantom.h"
#include "robdvt/sim/phantom_spec.h"

namespace robdvt {

struct RgbdFrame {
  RgbImage rgb;
  std::vector<std::uint16_t> depth;  // depth units (kDepthUnit m), row-major; 0 = no return
  Intrinsics intrinsics;
  Eigen::Isometry3d T_B_C_calibrated = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_B_C_true = Eigen::Isometry3d::Identity();
  std::int64_t index = 0;            // capture counter of the camera
};

// The seeded hand-eye calibration error ΔT = T_{C_true C_cal} described above.
Eigen::Isometry3d handEyeError(const PhantomHandEyeErrorSpec& error, std::uint64_t seed);

struct RgbdCameraOptions {
  int width = OffscreenRenderer::kDefaultWidth;
  int height = OffscreenRenderer::kDefaultHeight;
  double heightfield_cell = 0.002;  // m
  bool shadows = false;             // render the lights' shadow maps
  std::string robot_mjcf = WorldOptions{}.robot_mjcf;
};

class RgbdCamera {
 public:
  static constexpr const char* kCameraName = "wrist_camera";
  static constexpr double kDepthUnit = 0.001;  // m per depth unit (D435 default)
  static constexpr std::uint64_t kNoiseSeedSalt = 0x6465707468ULL;     // "depth"
  static constexpr std::uint64_t kHandEyeSeedSalt = 0x68616e64657965ULL;  // "handeye"

  // Builds the render model of `phantom`'s scene (the phantom is only read here). Throws
  // std::runtime_error if the scene does not load or no OSMesa context can be made,
  // std::invalid_argument for an image larger than the scene's offscreen buffer.
  explicit RgbdCamera(const Phantom& phantom, const RgbdCameraOptions& options = {});
  ~RgbdCamera();
  RgbdCamera(const RgbdCamera&) = delete;
  RgbdCamera& operator=(const RgbdCamera&) = delete;

  // Places the robot at joint positions q (rad) in the camera's own data and captures.
  void capture(const Vector7d& q, RgbdFrame& frame);
  // The same with the phantom (its mocap body MujocoWorld::kPhantomBody) at pose T_B_A.
  void capture(const Vector7d& q, const Pose& T_B_A, RgbdFrame& frame);

  const Intrinsics& intrinsics() const { return intrinsics_; }
  const Eigen::Isometry3d& calibrationError() const { return hand_eye_error_; }
  double depthNoise() const { return depth_noise_; }  // m, 1σ
  const mjModel* model() const { return model_; }

 private:
  mjModel* model_ = nullptr;
  mjData* data_ = nullptr;
  int camera_id_ = -1;
  int phantom_mocap_ = -1;
  int qpos_adr_[kDof] = {};
  std::unique_ptr<OffscreenRenderer> renderer_;
  Intrinsics intrinsics_;
  DepthImage metric_depth_;
  double depth_noise_;
  std::uint64_t noise_seed_;
  Eigen::Isometry3d hand_eye_error_;
  std::int64_t captures_ = 0;
};

// The camera survey pose: optical frame C `height` m above the middle of the arm's top (its
// ridge at half length), looking straight down (z_C = −z_B), image x along the arm axis (either
// way: the one nearer the ready pose's camera), so the whole arm and both stickers are in view.
// Solved by damped least squares on `model` from the ready pose within the Panda's joint limits.
// Returns q (rad); throws std::runtime_error naming the residual if the pose is not reached
// within 0.1 mm / 0.01 rad. Not real-time safe.
Vector7d cameraSurveyConfiguration(const Phantom& phantom, KdlModel& model, double height = 0.42);

}  // namespace robdvt
