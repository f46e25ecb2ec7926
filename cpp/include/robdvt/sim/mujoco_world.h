// The simulated world: MuJoCo 2.2 scene of the Panda with its probe tool over the arm phantom.
// MuJoCo integrates the rigid bodies and handles every contact except probe–tissue, which
// TissueContact computes from the analytic phantom surface and applies to the probe body
// (xfrc_applied) inside each step, so the F/T sensor, the joint torques and the external wrench
// all see it. A hand wrench can act on the handle (above the F/T sensor).
//
// The plant is not the controller's model (PhantomSpec::plant, unless plant.ideal):
//   * rotor inertia: MuJoCo armature B = plant.rotor_inertia; the torque command drives rotor and
//     link together, and the link-side joint torque sensor measures
//     linkTorque() = actuator torque − B·q̈, without the rotor;
//   * joint friction (jointFrictionTorque) on the link side of that sensor, from the joint
//     velocity at the start of each step (explicit, qfrc_applied);
//   * the probe body carries plant.payload_error (mass and centre of mass) beyond the URDF's tool;
//   * the tissue is TissueContact's stiffening, varying, viscoelastic law with its memory.
// The ideal plant keeps the MJCF's numerical armature B and joint damping b instead of rotor
// inertia and friction; the world integrates b explicitly on the motor side of the sensor
// (linkTorque() = actuator torque − b·dq − B·q̈), so the link-side torque stays exact.
//
// Construction refuses a phantom that the robot would start inside: at the start configuration
// kPandaReadyPose the probe face must not touch the skin and no robot body may touch the table or
// the phantom (PhantomSpecError naming the phantom and what intersects). The world is left at
// that configuration, at rest.
//
// The patient (patient_motion.h): the phantom's geoms (heightfield, stickers) sit on the mocap body
// kPhantomBody, whose pose is T_B_A; the tissue contact is computed in the phantom's frame A.
// Without a motion scenario T_B_A is the identity and the world is the still one bit for bit.
// With one, each step uses the pose of its start time, then notes the step's contact force
// (flinches) and moves the body to the pose of the step's end (its twist: the difference quotient
// over the step). Robot time restarts (and flinches re-arm) at setConfiguration().
//
// Units SI, frame B (= MuJoCo's world). Thread rules: one thread steps the world; step() and the
// accessors are real-time safe (no allocation, no lock, no I/O). Construction and
// setConfiguration() are not.
#pragma once

#include <memory>
#include <string>

#include <mujoco/mujoco.h>

#include "robdvt/control/payload_compensation.h"
#include "robdvt/core/data_paths.h"
#include "robdvt/core/pose_math.h"
#include "robdvt/core/types.h"
#include "robdvt/sim/patient_motion.h"
#include "robdvt/sim/phantom.h"
#include "robdvt/sim/tissue_contact.h"

namespace robdvt {

struct WorldOptions {
  std::string robot_mjcf = dataPath("models/panda/panda.xml");
  double heightfield_cell = 0.001;   // m, resolution of the rendered/colliding heightfield
  double friction = 0.05;            // gel-level probe–skin friction coefficient
  double friction_velocity = 0.002;  // m/s
};

// The torque joint friction takes from a motion at joint velocities dq (rad/s), N·m, per joint:
// coulomb·[tanh((dq + offset)/velocity) − tanh(offset/velocity)] + viscous·dq (PhantomFrictionSpec).
// Zero at rest; the plant applies its negative. Real-time safe.
Vector7d jointFrictionTorque(const PhantomFrictionSpec& friction, const Vector7d& dq);

class MujocoWorld {
 public:
  static constexpr const char* kPhantomBody = "phantom_body";  // the mocap body of the patient

  MujocoWorld(const PhantomSpec& spec, const WorldOptions& options = WorldOptions{});
  ~MujocoWorld();
  MujocoWorld(const MujocoWorld&) = delete;
  MujocoWorld& operator=(const MujocoWorld&) = delete;

  // The MJCF text of the scene (robot included by absolute path).
  static std::string sceneXml(const Phantom& phantom, const WorldOptions& options);
  // Puts mocap body `mocap` (mjModel::body_mocapid) of `data` at `pose` (in B). Real-time safe.
  static void writeMocapPose(mjData* data, int mocap, const Pose& pose);

  // Puts the robot at q with zero velocity and recomputes everything; the tissue under the probe
  // (if touched) is relaxed, the robot held still against gravity (linkTorque() = g(q)). Not for
  // the tick.
  void setConfiguration(const Vector7d& q);

  // The patient moves by `scenario` from now on (its times: this world's robot time). Not for
  // the tick.
  void setPatientMotion(const MotionScenario& scenario);
  // T_B_A and its twist as of time() (the pose the next step's tissue contact uses).
  const PhantomPose& phantomPose() const { return phantom_pose_; }
  const PatientMotion& patientMotion() const { return motion_; }

  // Applies total actuator torques (gravity included, N·m) and the current hand wrench for one
  // period, computing tissue contact and joint friction from the state at the start of the step.
  void step(const Vector7d& actuator_torque);

  // Hand wrench on the handle site, in B (force N, torque N·m about the handle site).
  void setHandWrench(const Vector6d& wrench_B) { hand_wrench_ = wrench_B; }

  double time() const { return data_->time; }
  double period() const { return model_->opt.timestep; }
  Vector7d q() const;
  Vector7d dq() const;
  // Ground-truth probe pose (site probe_tcp in B) and TCP twist (linear m/s, angular rad/s, in B)
  // as of the start of the last step, i.e. one period behind q() (exact after setConfiguration).
  Pose probePose() const;
  Vector6d probeTwist() const;
  // Wrench the F/T sensor applies to the probe subtree, in its site frame S (N, N·m), as computed
  // during the last step (one period behind q()). Exact: the sensor's errors are MujocoRobot's.
  Vector6d ftWrench() const;
  // Joint torques caused by everything outside the robot (tissue, hand, MuJoCo contacts, joint
  // limits) during the last step, N·m.
  Vector7d externalJointTorque() const { return external_torque_; }
  // The applied external wrench (tissue + hand) on the robot during the last step, at the TCP,
  // in B: force N, torque N·m about the TCP (MuJoCo contacts of other bodies not included).
  const Vector6d& externalWrench() const { return external_wrench_; }
  // Link-side joint torques during the last step (what a joint torque sensor measures, exact):
  // actuator torque − rotor inertia · q̈, N·m.
  const Vector7d& linkTorque() const { return link_torque_; }
  // Friction torque the joints lost during the last step (jointFrictionTorque), N·m.
  const Vector7d& frictionTorque() const { return friction_torque_; }
  // Rotor inertia (MuJoCo armature) per joint, kg·m².
  Vector7d rotorInertia() const;
  const TissueContactState& tissueContact() const { return contact_; }
  // Ground truth of what hangs on the F/T sensor (the probe subtree, payload error included),
  // COM in S.
  Payload payload() const;
  // Ground-truth F/T sensor frame S (site ft_site) orientation in B.
  Eigen::Matrix3d sensorRotation() const;

  const Phantom& phantom() const { return *phantom_; }
  const mjModel* model() const { return model_; }
  const mjData* data() const { return data_; }
  const std::string& xml() const { return xml_; }

 private:
  void build(const PhantomSpec& spec, const WorldOptions& options);
  void release();
  void applyPlant(const PhantomPlantSpec& plant);
  void refuseStartInsidePhantom();
  void movePhantom(double step_start);
  void writePhantomPose();  // phantom_pose_ into the mocap body

  std::unique_ptr<Phantom> phantom_;
  std::unique_ptr<TissueContact> tissue_;
  std::string xml_;
  mjModel* model_ = nullptr;
  mjData* data_ = nullptr;
  int probe_body_ = -1;
  int phantom_body_ = -1;
  int phantom_mocap_ = -1;
  int handle_body_ = -1;
  int tcp_site_ = -1;
  int handle_site_ = -1;
  int ft_site_ = -1;
  int ft_force_adr_ = -1;
  int ft_torque_adr_ = -1;
  int qpos_adr_[kDof] = {};
  int dof_adr_[kDof] = {};
  int actuator_[kDof] = {};
  bool friction_on_ = false;
  Vector7d motor_damping_ = Vector7d::Zero();  // N·m·s/rad, the ideal plant's numerical damping
  PhantomFrictionSpec friction_;
  Vector6d hand_wrench_ = Vector6d::Zero();
  TissueContactState contact_;
  TissueMemory tissue_memory_;
  PatientMotion motion_;
  PhantomPose phantom_pose_;
  Vector7d external_torque_ = Vector7d::Zero();
  Vector6d external_wrench_ = Vector6d::Zero();
  Vector7d link_torque_ = Vector7d::Zero();
  Vector7d friction_torque_ = Vector7d::Zero();
  mjtNum* qfrc_scratch_ = nullptr;  // nv, preallocated for mj_applyFT
};

}  // namespace robdvt
