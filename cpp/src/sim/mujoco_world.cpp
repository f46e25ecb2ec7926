#include "robdvt/sim/mujoco_world.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iomanip>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "robdvt/robot/panda_limits.h"

namespace robdvt {
namespace {

constexpr double kProbeFaceLengthX = 0.010;   // m, transducer face elevation width
constexpr double kProbeFaceLengthY = 0.0375;  // m, array footprint L_p

int requireId(const mjModel* model, mjtObj type, const std::string& name) {
  const int id = mj_name2id(model, type, name.c_str());
  if (id < 0) {
    throw std::runtime_error("robot model: missing " + std::string(mju_type2Str(type)) + " '" +
                             name + "' (models/panda/panda.xml defines the names the world needs)");
  }
  return id;
}

Eigen::Vector3d vec3(const mjtNum* v) { return Eigen::Vector3d(v[0], v[1], v[2]); }

Eigen::Matrix3d siteRotation(const mjData* data, int site) {
  return Eigen::Map<const Eigen::Matrix<mjtNum, 3, 3, Eigen::RowMajor>>(data->site_xmat + 9 * site);
}

// Adds a wrench acting at `point` (B) on `body` to MuJoCo's per-body applied forces (at the COM).
void addBodyWrench(const mjData* data, mjtNum* xfrc, int body, const Eigen::Vector3d& force,
                   const Eigen::Vector3d& torque_about_point, const Eigen::Vector3d& point) {
  const Eigen::Vector3d com = vec3(data->xipos + 3 * body);
  const Eigen::Vector3d torque_about_com = torque_about_point + (point - com).cross(force);
  for (int k = 0; k < 3; ++k) {
    xfrc[6 * body + k] += force[k];
    xfrc[6 * body + 3 + k] += torque_about_com[k];
  }
}

std::string millimetres(double metres) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.1f mm", metres * 1e3);
  return text;
}

}  // namespace

Vector7d jointFrictionTorque(const PhantomFrictionSpec& friction, const Vector7d& dq) {
  Vector7d torque;
  for (int j = 0; j < kDof; ++j) {
    const double v = friction.velocity[j];
    const double o = friction.offset[j];
    torque[j] = friction.coulomb[j] * (std::tanh((dq[j] + o) / v) - std::tanh(o / v)) +
                friction.viscous[j] * dq[j];
  }
  return torque;
}

std::string MujocoWorld::sceneXml(const Phantom& phantom, const WorldOptions& options) {
  const HeightfieldGrid grid = phantom.heightfield(options.heightfield_cell);
  const PhantomSpec& spec = phantom.spec();
  std::ostringstream xml;
  xml.precision(9);
  xml << "<mujoco model=\"robdvt-" << spec.name << "\">\n"
      << "  <include file=\"" << options.robot_mjcf << "\"/>\n"
      << "  <visual><quality shadowsize=\"1024\"/></visual>\n"
      << "  <asset>\n"
      << "    <hfield name=\"phantom\" nrow=\"" << grid.nrow << "\" ncol=\"" << grid.ncol
      << "\" size=\"" << grid.size[0] << ' ' << grid.size[1] << ' ' << grid.size[2] << ' '
      << grid.size[3] << "\"/>\n"
      << "    <texture name=\"table_wood\" type=\"2d\" builtin=\"flat\" rgb1=\"0.55 0.45 0.35\""
         " width=\"64\" height=\"64\" mark=\"random\" random=\"0.05\" markrgb=\"0.5 0.4 0.3\"/>\n"
      << "    <material name=\"table\" texture=\"table_wood\" texrepeat=\"8 8\"/>\n"
      << "    <material name=\"skin\" rgba=\"0.93 0.76 0.66 1\" specular=\"0.2\" shininess=\"0.3\"/>\n"
      << "  </asset>\n"
      << "  <worldbody>\n"
      << "    <light name=\"top\" pos=\"0.4 0 1.6\" dir=\"0 0 -1\" diffuse=\"0.8 0.8 0.8\"/>\n"
      << "    <light name=\"side\" pos=\"1.2 -1.0 1.2\" dir=\"-0.6 0.5 -0.6\" diffuse=\"0.4 0.4 0.4\"/>\n"
      << "    <geom name=\"table\" type=\"box\" pos=\"0.45 0 " << spec.arm.origin[2] - 0.0201
      << "\" size=\"0.6 0.6 0.02\" material=\"table\" contype=\"1\" conaffinity=\"1\"/>\n"
      << "    <body name=\"" << kPhantomBody << "\" mocap=\"true\">\n"
      << "      <geom name=\"phantom\" type=\"hfield\" hfield=\"phantom\" pos=\"" << grid.center.x()
      << ' ' << grid.center.y() << ' ' << grid.base_z << "\" material=\"skin\" contype=\"1\""
         " conaffinity=\"1\"/>\n";
  const char* sticker_names[2] = {"sticker_start", "sticker_end"};
  const char* sticker_colours[2] = {"0.9 0.05 0.05 1", "0.05 0.75 0.1 1"};
  for (int k = 0; k < 2; ++k) {
    const Eigen::Vector3d centre = phantom.stickerCenter(k == 0);
    const Eigen::Vector3d normal = phantom.surfaceNormal(centre.x(), centre.y());
    xml << "      <geom name=\"" << sticker_names[k] << "\" type=\"cylinder\" size=\""
        << phantom.stickerRadius() << " 0.0004\" pos=\"" << centre.x() << ' ' << centre.y() << ' '
        << centre.z() << "\" zaxis=\"" << normal.x() << ' ' << normal.y() << ' ' << normal.z()
        << "\" rgba=\"" << sticker_colours[k] << "\" contype=\"0\" conaffinity=\"0\"/>\n";
  }
  xml << "    </body>\n  </worldbody>\n"
      << "  <contact><exclude body1=\"world\" body2=\"" << kPhantomBody << "\"/></contact>\n"
      << "</mujoco>\n";
  return xml.str();
}

MujocoWorld::MujocoWorld(const PhantomSpec& spec, const WorldOptions& options)
    : phantom_(std::make_unique<Phantom>(spec)) {
  try {
    build(spec, options);
  } catch (...) {
    release();
    throw;
  }
}

void MujocoWorld::build(const PhantomSpec& spec, const WorldOptions& options) {
  xml_ = sceneXml(*phantom_, options);
  mjVFS vfs;
  mj_defaultVFS(&vfs);
  const char* kSceneName = "robdvt_scene.xml";
  mj_makeEmptyFileVFS(&vfs, kSceneName, static_cast<int>(xml_.size()));
  std::memcpy(vfs.filedata[mj_findFileVFS(&vfs, kSceneName)], xml_.data(), xml_.size());
  char error[1024] = {0};
  model_ = mj_loadXML(kSceneName, &vfs, error, sizeof(error));
  mj_deleteVFS(&vfs);
  if (!model_) {
    throw std::runtime_error("scene for phantom '" + spec.name + "' (robot " + options.robot_mjcf +
                             "): MuJoCo could not load it: " + error);
  }
  const HeightfieldGrid grid = phantom_->heightfield(options.heightfield_cell);
  const int hfield = requireId(model_, mjOBJ_HFIELD, "phantom");
  std::copy(grid.data.begin(), grid.data.end(),
            model_->hfield_data + model_->hfield_adr[hfield]);
  data_ = mj_makeData(model_);

  for (int j = 0; j < kDof; ++j) {
    const std::string joint = "panda_joint" + std::to_string(j + 1);
    const int joint_id = requireId(model_, mjOBJ_JOINT, joint);
    qpos_adr_[j] = model_->jnt_qposadr[joint_id];
    dof_adr_[j] = model_->jnt_dofadr[joint_id];
    actuator_[j] = requireId(model_, mjOBJ_ACTUATOR, joint + "_motor");
  }
  probe_body_ = requireId(model_, mjOBJ_BODY, "probe");
  phantom_body_ = requireId(model_, mjOBJ_BODY, kPhantomBody);
  phantom_mocap_ = model_->body_mocapid[phantom_body_];
  handle_body_ = requireId(model_, mjOBJ_BODY, "handle");
  tcp_site_ = requireId(model_, mjOBJ_SITE, "probe_tcp");
  handle_site_ = requireId(model_, mjOBJ_SITE, "handle_site");
  ft_site_ = requireId(model_, mjOBJ_SITE, "ft_site");
  ft_force_adr_ = model_->sensor_adr[requireId(model_, mjOBJ_SENSOR, "ft_force")];
  ft_torque_adr_ = model_->sensor_adr[requireId(model_, mjOBJ_SENSOR, "ft_torque")];
  qfrc_scratch_ = new mjtNum[model_->nv];
  // The MJCF's (numerical) joint damping is integrated here, explicitly: MuJoCo's Euler step
  // would integrate it implicitly, with an acceleration that is not data->qacc.
  for (int j = 0; j < kDof; ++j) {
    motor_damping_[j] = model_->dof_damping[dof_adr_[j]];
    model_->dof_damping[dof_adr_[j]] = 0.0;
  }

  TissueContactParams tissue;
  tissue.law = tissueLaw(spec);
  tissue.friction = options.friction;
  tissue.friction_velocity = options.friction_velocity;
  tissue.face_length_x = kProbeFaceLengthX;
  tissue.face_length_y = kProbeFaceLengthY;
  tissue_ = std::make_unique<TissueContact>(*phantom_, tissue);
  if (!spec.plant.ideal) applyPlant(spec.plant);
  refuseStartInsidePhantom();
}

void MujocoWorld::applyPlant(const PhantomPlantSpec& plant) {
  for (int j = 0; j < kDof; ++j) model_->dof_armature[dof_adr_[j]] = plant.rotor_inertia[j];
  motor_damping_.setZero();
  friction_on_ = true;
  friction_ = plant.friction;

  // Payload error: the probe body takes the extra mass, placed so that the probe subtree's
  // centre of mass moves by payload_error.com (in S = the probe body frame); its rotational
  // inertia stays. MuJoCo's derived constants (subtree masses, M at qpos0) are then recomputed.
  mj_forward(model_, data_);
  const int b = probe_body_;
  const Eigen::Matrix3d R_B_probe =
      Eigen::Map<const Eigen::Matrix<mjtNum, 3, 3, Eigen::RowMajor>>(data_->xmat + 9 * b);
  const Eigen::Vector3d origin = vec3(data_->xpos + 3 * b);
  const double subtree_mass = model_->body_subtreemass[b];
  const Eigen::Vector3d subtree_com = R_B_probe.transpose() * (vec3(data_->subtree_com + 3 * b) - origin);
  const double own_mass = model_->body_mass[b];
  const Eigen::Vector3d own_com = vec3(model_->body_ipos + 3 * b);
  const double new_mass = own_mass + plant.payload_error.mass;
  const Eigen::Vector3d com_error(plant.payload_error.com[0], plant.payload_error.com[1],
                                  plant.payload_error.com[2]);
  const Eigen::Vector3d new_com =
      ((subtree_mass + plant.payload_error.mass) * (subtree_com + com_error) - subtree_mass * subtree_com +
       own_mass * own_com) / new_mass;
  model_->body_mass[b] = new_mass;
  for (int k = 0; k < 3; ++k) model_->body_ipos[3 * b + k] = new_com[k];
  mj_setConst(model_, data_);
}

void MujocoWorld::refuseStartInsidePhantom() {
  setConfiguration(toVector7d(kPandaReadyPose));
  std::vector<std::string> problems;
  if (contact_.in_contact) {
    const Eigen::Vector3d p = probePose().position;
    std::ostringstream text;
    text << std::fixed << std::setprecision(3) << "probe tissue contact: the probe face is " << millimetres(contact_.indentation)
         << " inside the skin at (" << p.x() << ", " << p.y() << ", " << p.z() << ") m";
    problems.push_back(text.str());
  }
  // MuJoCo contacts with a robot body, one line per pair of bodies/geoms, deepest first.
  struct Touch {
    std::string what;
    double penetration;
  };
  std::vector<Touch> touches;
  for (int i = 0; i < data_->ncon; ++i) {
    const mjContact& contact = data_->contact[i];
    int bodies[2] = {model_->geom_bodyid[contact.geom1], model_->geom_bodyid[contact.geom2]};
    for (int& body : bodies) body = body == phantom_body_ ? 0 : body;  // the patient is scene
    if (bodies[0] == 0 && bodies[1] == 0) continue;  // static scene geoms
    const int robot = bodies[0] != 0 ? 0 : 1;
    const int other = 1 - robot;
    const auto name = [this](mjtObj type, int id) {
      const char* text = mj_id2name(model_, type, id);
      return std::string(text ? text : "?");
    };
    const std::string what =
        "robot body '" + name(mjOBJ_BODY, bodies[robot]) + "' touches " +
        (bodies[other] == 0 ? "'" + name(mjOBJ_GEOM, other == 0 ? contact.geom1 : contact.geom2) + "'"
                            : "robot body '" + name(mjOBJ_BODY, bodies[other]) + "'");
    auto same = std::find_if(touches.begin(), touches.end(), [&](const Touch& t) { return t.what == what; });
    if (same == touches.end()) {
      touches.push_back(Touch{what, -contact.dist});
    } else {
      same->penetration = std::max(same->penetration, -contact.dist);
    }
  }
  std::sort(touches.begin(), touches.end(),
            [](const Touch& a, const Touch& b) { return a.penetration > b.penetration; });
  for (const Touch& touch : touches) {
    problems.push_back("MuJoCo contact: " + touch.what + " (penetration " + millimetres(touch.penetration) + ")");
  }
  if (problems.empty()) return;
  std::string message = "phantom '" + phantom_->spec().name +
                        "': the robot would start inside it at its start configuration (kPandaReadyPose): ";
  for (std::size_t i = 0; i < problems.size(); ++i) message += (i ? "; " : "") + problems[i];
  throw PhantomSpecError(message + ". Move the phantom (arm.origin) away from the robot.");
}

MujocoWorld::~MujocoWorld() { release(); }

void MujocoWorld::release() {
  delete[] qfrc_scratch_;
  qfrc_scratch_ = nullptr;
  if (data_) mj_deleteData(data_);
  data_ = nullptr;
  if (model_) mj_deleteModel(model_);
  model_ = nullptr;
}

void MujocoWorld::setConfiguration(const Vector7d& q) {
  mj_resetData(model_, data_);
  motion_.reset();
  phantom_pose_ = PhantomPose{motion_.pose(data_->time), Vector6d::Zero()};
  writePhantomPose();
  for (int j = 0; j < kDof; ++j) data_->qpos[qpos_adr_[j]] = q[j];
  mj_forward(model_, data_);
  // Held still against gravity, so that the sensors read the static load.
  for (int j = 0; j < kDof; ++j) data_->ctrl[actuator_[j]] = data_->qfrc_bias[dof_adr_[j]];
  mj_forward(model_, data_);
  const Pose tcp = probePose();
  tissue_->compute(tcp.position, tcp.orientation.toRotationMatrix(), Vector6d::Zero(),
                   PhantomPose{phantom_pose_.T_B_A, Vector6d::Zero()}, contact_);
  TissueContact::relax(contact_, tissue_memory_);
  for (int j = 0; j < kDof; ++j) link_torque_[j] = data_->qfrc_bias[dof_adr_[j]];
  external_torque_.setZero();
  external_wrench_.setZero();
  friction_torque_.setZero();
}

void MujocoWorld::step(const Vector7d& actuator_torque) {
  mj_step1(model_, data_);

  const Pose tcp = probePose();
  const Vector6d twist = probeTwist();
  const double step_start = data_->time;
  tissue_->compute(tcp.position, tcp.orientation.toRotationMatrix(), twist, period(), tissue_memory_,
                   phantom_pose_, contact_);
  mju_zero(data_->xfrc_applied, 6 * model_->nbody);
  addBodyWrench(data_, data_->xfrc_applied, probe_body_, contact_.force, contact_.torque,
                tcp.position);
  const Eigen::Vector3d handle = vec3(data_->site_xpos + 3 * handle_site_);
  addBodyWrench(data_, data_->xfrc_applied, handle_body_, hand_wrench_.head<3>(),
                hand_wrench_.tail<3>(), handle);
  external_wrench_.head<3>() = contact_.force + hand_wrench_.head<3>();
  external_wrench_.tail<3>() = contact_.torque + hand_wrench_.tail<3>() +
                               (handle - tcp.position).cross(Eigen::Vector3d(hand_wrench_.head<3>()));
  for (int j = 0; j < kDof; ++j) data_->ctrl[actuator_[j]] = actuator_torque[j];
  const Vector7d velocity = dq();
  if (friction_on_) friction_torque_ = jointFrictionTorque(friction_, velocity);
  const Vector7d motor_damping_torque = motor_damping_.cwiseProduct(velocity);
  for (int j = 0; j < kDof; ++j) {
    data_->qfrc_applied[dof_adr_[j]] = -friction_torque_[j] - motor_damping_torque[j];
  }

  mj_step2(model_, data_);
  if (!motion_.still()) movePhantom(step_start);

  // The torque sensor sits between rotor and link: it sees neither the rotor's inertia nor the
  // motor-side damping, and it sees the (link-side) friction through the link's motion.
  for (int j = 0; j < kDof; ++j) {
    const int dof = dof_adr_[j];
    link_torque_[j] = data_->qfrc_actuator[dof] - motor_damping_torque[j] -
                      model_->dof_armature[dof] * data_->qacc[dof];
  }

  // External joint torques of this step: applied body wrenches mapped through the Jacobians,
  // plus MuJoCo's constraint forces (contacts of links with the table, joint limits).
  mju_zero(qfrc_scratch_, model_->nv);
  for (int body : {probe_body_, handle_body_}) {
    const mjtNum* wrench = data_->xfrc_applied + 6 * body;
    mj_applyFT(model_, data_, wrench, wrench + 3, data_->xipos + 3 * body, body, qfrc_scratch_);
  }
  for (int j = 0; j < kDof; ++j) {
    external_torque_[j] = qfrc_scratch_[dof_adr_[j]] + data_->qfrc_constraint[dof_adr_[j]];
  }
}

void MujocoWorld::setPatientMotion(const MotionScenario& scenario) {
  motion_ = PatientMotion(scenario, *phantom_);
  phantom_pose_ = PhantomPose{motion_.pose(data_->time), Vector6d::Zero()};
  writePhantomPose();
  mj_kinematics(model_, data_);
}

void MujocoWorld::movePhantom(double step_start) {
  motion_.noteContactForce(step_start, contact_.normal_force);
  const Pose previous = phantom_pose_.T_B_A;
  phantom_pose_.T_B_A = motion_.pose(data_->time);
  const double dt = data_->time - step_start;
  phantom_pose_.twist.head<3>() = (phantom_pose_.T_B_A.position - previous.position) / dt;
  const Eigen::AngleAxisd turn(phantom_pose_.T_B_A.orientation * previous.orientation.conjugate());
  phantom_pose_.twist.tail<3>() = turn.angle() / dt * turn.axis();
  writePhantomPose();
}

void MujocoWorld::writePhantomPose() { writeMocapPose(data_, phantom_mocap_, phantom_pose_.T_B_A); }

void MujocoWorld::writeMocapPose(mjData* data, int mocap, const Pose& pose) {
  for (int k = 0; k < 3; ++k) data->mocap_pos[3 * mocap + k] = pose.position[k];
  data->mocap_quat[4 * mocap + 0] = pose.orientation.w();
  data->mocap_quat[4 * mocap + 1] = pose.orientation.x();
  data->mocap_quat[4 * mocap + 2] = pose.orientation.y();
  data->mocap_quat[4 * mocap + 3] = pose.orientation.z();
}

Vector7d MujocoWorld::q() const {
  Vector7d q;
  for (int j = 0; j < kDof; ++j) q[j] = data_->qpos[qpos_adr_[j]];
  return q;
}

Vector7d MujocoWorld::dq() const {
  Vector7d dq;
  for (int j = 0; j < kDof; ++j) dq[j] = data_->qvel[dof_adr_[j]];
  return dq;
}

Pose MujocoWorld::probePose() const {
  Pose pose;
  pose.position = vec3(data_->site_xpos + 3 * tcp_site_);
  pose.orientation = Eigen::Quaterniond(siteRotation(data_, tcp_site_)).normalized();
  return pose;
}

Vector6d MujocoWorld::probeTwist() const {
  mjtNum velocity[6];  // MuJoCo order: angular, linear; world-aligned at the site
  mj_objectVelocity(model_, data_, mjOBJ_SITE, tcp_site_, velocity, 0);
  Vector6d twist;
  twist << velocity[3], velocity[4], velocity[5], velocity[0], velocity[1], velocity[2];
  return twist;
}

Vector7d MujocoWorld::rotorInertia() const {
  Vector7d inertia;
  for (int j = 0; j < kDof; ++j) inertia[j] = model_->dof_armature[dof_adr_[j]];
  return inertia;
}

Eigen::Matrix3d MujocoWorld::sensorRotation() const { return siteRotation(data_, ft_site_); }

Payload MujocoWorld::payload() const {
  Payload payload;
  payload.mass = model_->body_subtreemass[probe_body_];
  payload.com_S = sensorRotation().transpose() *
                  (vec3(data_->subtree_com + 3 * probe_body_) - vec3(data_->site_xpos + 3 * ft_site_));
  return payload;
}

Vector6d MujocoWorld::ftWrench() const {
  Vector6d wrench;
  for (int k = 0; k < 3; ++k) {
    wrench[k] = data_->sensordata[ft_force_adr_ + k];
    wrench[3 + k] = data_->sensordata[ft_torque_adr_ + k];
  }
  return wrench;
}

}  // namespace robdvt
