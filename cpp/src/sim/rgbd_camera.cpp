#include "robdvt/sim/rgbd_camera.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>

#include "robdvt/robot/panda_limits.h"

namespace robdvt {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::uint64_t splitmix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// Uniform in (0, 1) from the top 53 bits.
double unit(std::uint64_t h) { return (static_cast<double>(h >> 11) + 0.5) * 0x1.0p-53; }

Eigen::Vector3d randomDirection(std::uint64_t& state) {
  const double z = 2.0 * unit(state = splitmix(state)) - 1.0;
  const double phi = 2.0 * kPi * unit(state = splitmix(state));
  const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
  return Eigen::Vector3d(r * std::cos(phi), r * std::sin(phi), z);
}

}  // namespace

Eigen::Isometry3d handEyeError(const PhantomHandEyeErrorSpec& error, std::uint64_t seed) {
  std::uint64_t state = seed ^ RgbdCamera::kHandEyeSeedSalt;
  const Eigen::Vector3d axis = randomDirection(state);
  const Eigen::Vector3d direction = randomDirection(state);
  Eigen::Isometry3d delta = Eigen::Isometry3d::Identity();
  delta.linear() = Eigen::AngleAxisd(error.rotation_deg * kPi / 180.0, axis).toRotationMatrix();
  delta.translation() = error.translation * direction;
  return delta;
}

RgbdCamera::RgbdCamera(const Phantom& phantom, const RgbdCameraOptions& options)
    : depth_noise_(phantom.spec().sensors.depth_noise),
      noise_seed_(splitmix(sensorNoiseSeed(phantom.spec()) ^ kNoiseSeedSalt)),
      hand_eye_error_(handEyeError(phantom.spec().sensors.hand_eye_error, phantom.spec().seed)) {
  WorldOptions world;
  world.robot_mjcf = options.robot_mjcf;
  world.heightfield_cell = options.heightfield_cell;
  const std::string xml = MujocoWorld::sceneXml(phantom, world);
  std::unique_ptr<mjVFS> vfs(new mjVFS);  // ~2 MB of inline names: never on the stack
  mj_defaultVFS(vfs.get());
  const char* kSceneName = "robdvt_camera_scene.xml";
  mj_makeEmptyFileVFS(vfs.get(), kSceneName, static_cast<int>(xml.size()));
  std::memcpy(vfs->filedata[mj_findFileVFS(vfs.get(), kSceneName)], xml.data(), xml.size());
  char error[1024] = "";
  model_ = mj_loadXML(kSceneName, vfs.get(), error, sizeof(error));
  mj_deleteVFS(vfs.get());
  if (!model_) {
    throw std::runtime_error("RgbdCamera: scene of phantom '" + phantom.spec().name +
                             "' did not load: " + error);
  }
  const HeightfieldGrid grid = phantom.heightfield(options.heightfield_cell);
  const int hfield = mj_name2id(model_, mjOBJ_HFIELD, "phantom");
  camera_id_ = mj_name2id(model_, mjOBJ_CAMERA, kCameraName);
  const int phantom_body = mj_name2id(model_, mjOBJ_BODY, MujocoWorld::kPhantomBody);
  phantom_mocap_ = phantom_body < 0 ? -1 : model_->body_mocapid[phantom_body];
  if (hfield < 0 || camera_id_ < 0 || phantom_mocap_ < 0) {
    mj_deleteModel(model_);
    throw std::invalid_argument(std::string("RgbdCamera: the scene lacks hfield 'phantom', mocap body '") +
                                MujocoWorld::kPhantomBody + "' or camera '" + kCameraName + "'");
  }
  std::copy(grid.data.begin(), grid.data.end(), model_->hfield_data + model_->hfield_adr[hfield]);
  if (!options.shadows) {
    for (int i = 0; i < model_->nlight; ++i) model_->light_castshadow[i] = 0;
  }
  for (int j = 0; j < kDof; ++j) {
    const std::string joint = "panda_joint" + std::to_string(j + 1);
    const int id = mj_name2id(model_, mjOBJ_JOINT, joint.c_str());
    if (id < 0) {
      mj_deleteModel(model_);
      throw std::invalid_argument("RgbdCamera: the scene lacks joint '" + joint + "'");
    }
    qpos_adr_[j] = model_->jnt_qposadr[id];
  }
  data_ = mj_makeData(model_);
  try {
    renderer_ = std::make_unique<OffscreenRenderer>(model_, options.width, options.height,
                                                    PixelSampling::kPixelCentre);
  } catch (...) {
    mj_deleteData(data_);
    mj_deleteModel(model_);
    throw;
  }
  intrinsics_ = renderer_->intrinsics(kCameraName);
}

RgbdCamera::~RgbdCamera() {
  renderer_.reset();
  if (data_) mj_deleteData(data_);
  if (model_) mj_deleteModel(model_);
}

void RgbdCamera::capture(const Vector7d& q, RgbdFrame& frame) { capture(q, Pose{}, frame); }

void RgbdCamera::capture(const Vector7d& q, const Pose& T_B_A, RgbdFrame& frame) {
  for (int j = 0; j < kDof; ++j) data_->qpos[qpos_adr_[j]] = q[j];
  MujocoWorld::writeMocapPose(data_, phantom_mocap_, T_B_A);
  mj_kinematics(model_, data_);
  mj_comPos(model_, data_);
  mj_camlight(model_, data_);
  renderer_->renderFixedCamera(data_, kCameraName, frame.rgb, metric_depth_);
  frame.intrinsics = intrinsics_;
  frame.index = captures_++;

  // MuJoCo camera axes (x right, y up, looking along −z) → optical (x right, y down, z forward).
  const Eigen::Map<const Eigen::Matrix<mjtNum, 3, 3, Eigen::RowMajor>> R_mj(data_->cam_xmat + 9 * camera_id_);
  frame.T_B_C_true = Eigen::Isometry3d::Identity();
  frame.T_B_C_true.linear() = R_mj * Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();
  frame.T_B_C_true.translation() = Eigen::Vector3d(data_->cam_xpos[3 * camera_id_],
                                                   data_->cam_xpos[3 * camera_id_ + 1],
                                                   data_->cam_xpos[3 * camera_id_ + 2]);
  frame.T_B_C_calibrated = frame.T_B_C_true * hand_eye_error_;

  const std::size_t n = metric_depth_.data.size();
  frame.depth.resize(n);
  const std::uint64_t frame_seed = splitmix(noise_seed_ ^ static_cast<std::uint64_t>(frame.index));
  constexpr double kMaxUnits = std::numeric_limits<std::uint16_t>::max();
  for (std::size_t i = 0; i < n; i += 2) {
    // Box–Muller: two normals per counter.
    const std::uint64_t h1 = splitmix(frame_seed + 2 * i);
    const std::uint64_t h2 = splitmix(frame_seed + 2 * i + 1);
    const double radius = depth_noise_ * std::sqrt(-2.0 * std::log(unit(h1)));
    const double angle = 2.0 * kPi * unit(h2);
    const double noise[2] = {radius * std::cos(angle), radius * std::sin(angle)};
    for (std::size_t k = 0; k < 2 && i + k < n; ++k) {
      const float z = metric_depth_.data[i + k];
      if (z == kNoDepth) {
        frame.depth[i + k] = 0;
        continue;
      }
      const double units = std::round((z + noise[k]) / kDepthUnit);
      frame.depth[i + k] = static_cast<std::uint16_t>(std::min(kMaxUnits, std::max(1.0, units)));
    }
  }
}

Vector7d cameraSurveyConfiguration(const Phantom& phantom, KdlModel& model, double height) {
  constexpr int kIterations = 500;
  constexpr double kDamping = 1e-4;
  constexpr double kMaxStep = 0.2;  // rad per iteration
  const Eigen::Isometry3d T_F_P = model.flangeToFrame("probe_tcp");
  const Eigen::Isometry3d T_P_C = T_F_P.inverse() * model.flangeToFrame("camera_optical");
  const Vector7d q_min = toVector7d(kPandaQMin), q_max = toVector7d(kPandaQMax);
  const Vector7d q_ready = toVector7d(kPandaReadyPose);

  Eigen::Isometry3d T_B_P;
  model.pose(q_ready, T_B_P);
  const Eigen::Matrix3d R_ready = (T_B_P * T_P_C).linear();
  const Eigen::Vector3d& a = phantom.axisDirection();
  const Eigen::Vector3d z = -Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d x = a.dot(R_ready.col(0)) >= 0.0 ? a : Eigen::Vector3d(-a);
  Eigen::Matrix3d R_target;
  R_target << x, z.cross(x), z;
  const Eigen::Vector3d p_target = phantom.armAxisPoint(0.5) + Eigen::Vector3d(0.0, 0.0, height);

  Vector7d q = q_ready;
  Vector6d error = Vector6d::Zero();
  for (int i = 0; i < kIterations; ++i) {
    model.pose(q, T_B_P);
    const Eigen::Isometry3d T_B_C = T_B_P * T_P_C;
    error.head<3>() = p_target - T_B_C.translation();
    const Eigen::AngleAxisd rotation(R_target * T_B_C.linear().transpose());
    error.tail<3>() = rotation.angle() * rotation.axis();
    if (error.head<3>().norm() < 1e-6 && error.tail<3>().norm() < 1e-6) break;
    Jacobian J;
    model.jacobian(q, J);
    // Camera-origin velocity = v_P + ω × (p_C − p_P).
    const Eigen::Vector3d offset = T_B_C.translation() - T_B_P.translation();
    for (int j = 0; j < kDof; ++j) J.block<3, 1>(0, j) += J.block<3, 1>(3, j).cross(offset);
    Vector7d step = J.transpose() * (J * J.transpose() + kDamping * Matrix6d::Identity()).ldlt().solve(error);
    if (step.cwiseAbs().maxCoeff() > kMaxStep) step *= kMaxStep / step.cwiseAbs().maxCoeff();
    q = (q + step).cwiseMax(q_min).cwiseMin(q_max);
  }
  if (error.head<3>().norm() > 1e-4 || error.tail<3>().norm() > 1e-2) {
    throw std::runtime_error("cameraSurveyConfiguration: camera pose " + std::to_string(height) +
                             " m above the arm not reached (residual " +
                             std::to_string(error.head<3>().norm()) + " m, " +
                             std::to_string(error.tail<3>().norm()) + " rad)");
  }
  return q;
}

}  // namespace robdvt
