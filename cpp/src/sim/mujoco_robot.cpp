#include "robdvt/sim/mujoco_robot.h"

#include <Eigen/Cholesky>
#include <cmath>

namespace robdvt {

MujocoRobot::MujocoRobot(MujocoWorld& world, const std::string& urdf_path,
                         const RobotSimNoise& sensors)
    : world_(world),
      model_(urdf_path),
      sensors_(sensors),
      estimate_gain_(lowPassGain(sensors.joint_torque.estimate_bandwidth, world.period())),
      ft_gain_(lowPassGain(sensors.ft.bandwidth, world.period())),
      rng_(sensors.seed),
      ft_bias_(sensors.ft.initial_bias) {
  refreshState();
}

Vector6d MujocoRobot::wrenchFromTorque(const Vector7d& tau) {
  constexpr double kRegularisation = 1e-6;  // keeps (J Jᵀ)⁻¹ bounded near singularities
  const Matrix6d JJt = jacobian_ * jacobian_.transpose() + kRegularisation * Matrix6d::Identity();
  return JJt.ldlt().solve(jacobian_ * tau);
}

SimulationTruth MujocoRobot::simulationTruth() const {
  SimulationTruth truth;
  const Eigen::Vector3d n_z = world_.probePose().orientation * Eigen::Vector3d::UnitZ();
  truth.contact_force = -n_z.dot(world_.tissueContact().force);
  truth.phantom_pose = world_.phantomPose().T_B_A;
  truth.phantom_twist = world_.phantomPose().twist;
  return truth;
}

void MujocoRobot::refreshState() {
  state_.time = world_.time();
  state_.q = world_.q();
  state_.dq = world_.dq();
  model_.gravity(state_.q, gravity_);
  for (int j = 0; j < kDof; ++j) {
    state_.tau_J[j] = world_.linkTorque()[j] + sensors_.joint_torque.noise * unit_normal_(rng_);
  }
  // At rest: the estimate is the nominal gravity against the measured holding torque.
  state_.tau_ext_hat = gravity_ - state_.tau_J;
  model_.jacobian(state_.q, jacobian_);
  state_.O_F_ext_hat_K = wrenchFromTorque(state_.tau_ext_hat);
  ft_filtered_ = world_.ftWrench();
  state_.ft_wrench_S = ft_filtered_ + ft_bias_;
}

void MujocoRobot::step(const Vector7d& tau_command) {
  const Vector7d q_start = state_.q;
  const Vector7d dq_start = state_.dq;
  model_.gravity(q_start, gravity_);
  friction_compensation_ = frictionCompensation(dq_start);
  if (hand_input_ != nullptr) world_.setHandWrench(hand_input_->wrenchAt(world_.time()));
  world_.step(tau_command + gravity_ + friction_compensation_);
  readState(q_start, dq_start);
}

Vector7d MujocoRobot::frictionCompensation(const Vector7d& dq) const {
  const PhantomPlantSpec& plant = world_.phantom().spec().plant;
  if (plant.ideal || plant.friction_compensation == 0.0) return Vector7d::Zero();
  return plant.friction_compensation * jointFrictionTorque(plant.friction, dq);
}

void MujocoRobot::readState(const Vector7d& q_start, const Vector7d& dq_start) {
  const double dt = world_.period();
  state_.time = world_.time();
  state_.q = world_.q();
  state_.dq = world_.dq();
  for (int j = 0; j < kDof; ++j) {
    state_.tau_J[j] = world_.linkTorque()[j] + sensors_.joint_torque.noise * unit_normal_(rng_);
  }
  model_.massMatrix(q_start, mass_);
  model_.coriolis(q_start, dq_start, coriolis_);
  const Vector7d ddq = (state_.dq - dq_start) / dt;
  const Vector7d raw = mass_ * ddq + coriolis_ + gravity_ + friction_compensation_ - state_.tau_J;
  state_.tau_ext_hat += estimate_gain_ * (raw - state_.tau_ext_hat);
  model_.jacobian(q_start, jacobian_);
  state_.O_F_ext_hat_K = wrenchFromTorque(state_.tau_ext_hat);

  ft_filtered_ += ft_gain_ * (world_.ftWrench() - ft_filtered_);
  const double sqrt_dt = std::sqrt(dt);
  for (int k = 0; k < 6; ++k) {
    const bool force = k < 3;
    ft_bias_[k] += (force ? sensors_.ft.force_drift : sensors_.ft.torque_drift) * sqrt_dt * unit_normal_(rng_);
    state_.ft_wrench_S[k] = ft_filtered_[k] + ft_bias_[k] +
                            (force ? sensors_.ft.force_noise : sensors_.ft.torque_noise) * unit_normal_(rng_);
  }
}

}  // namespace robdvt
