#include "robdvt/robot/mujoco_robot.h"

#include <Eigen/Cholesky>

namespace robdvt {

MujocoRobot::MujocoRobot(MujocoWorld& world, const std::string& urdf_path,
                         const RobotSimNoise& noise)
    : world_(world), model_(urdf_path), noise_(noise), rng_(noise.seed) {
  refreshState();
}

void MujocoRobot::refreshState() {
  model_.gravity(world_.q(), gravity_);
  readState(gravity_);
}

void MujocoRobot::step(const Vector7d& tau_command) {
  model_.gravity(state_.q, gravity_);
  const Vector7d actuator_torque = tau_command + gravity_;
  world_.step(actuator_torque);
  readState(actuator_torque);
}

void MujocoRobot::readState(const Vector7d& actuator_torque) {
  state_.time = world_.time();
  state_.q = world_.q();
  state_.dq = world_.dq();
  state_.tau_J = actuator_torque;
  for (int j = 0; j < kDof; ++j) {
    state_.tau_ext_hat[j] = world_.externalJointTorque()[j] + noise_.ext_torque_bias[j] +
                            noise_.ext_torque * unit_normal_(rng_);
  }
  // O_F_ext_hat_K = (J Jᵀ)⁻¹ J tau_ext: the wrench at P whose Jᵀ-image best explains tau_ext.
  constexpr double kRegularisation = 1e-6;
  model_.jacobian(state_.q, jacobian_);
  const Matrix6d JJt = jacobian_ * jacobian_.transpose() + kRegularisation * Matrix6d::Identity();
  state_.O_F_ext_hat_K = JJt.ldlt().solve(jacobian_ * state_.tau_ext_hat);
  const Vector6d ft = world_.ftWrench();
  for (int k = 0; k < 3; ++k) {
    state_.ft_wrench_S[k] = ft[k] + noise_.ft_force * unit_normal_(rng_);
    state_.ft_wrench_S[3 + k] = ft[3 + k] + noise_.ft_torque * unit_normal_(rng_);
  }
}

}  // namespace robdvt
