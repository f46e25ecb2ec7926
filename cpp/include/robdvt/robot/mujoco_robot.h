// RobotInterface backend on the MuJoCo world: behaves like libfranka's torque interface.
// The command is torque without gravity; the backend adds g(q) from the robot's own model, and
// reports tau_J, the external torque/wrench estimates (with configurable noise and bias) and the
// raw F/T sensor wrench (with the phantom spec's sensor noise). Real-time safe step().
#pragma once

#include <random>

#include "robdvt/robot/kdl_model.h"
#include "robdvt/robot/robot_interface.h"
#include "robdvt/robot/sim_noise.h"
#include "robdvt/sim/mujoco_world.h"

namespace robdvt {

class MujocoRobot final : public RobotInterface {
 public:
  MujocoRobot(MujocoWorld& world, const std::string& urdf_path, const RobotSimNoise& noise);

  const RobotState& state() const override { return state_; }
  void step(const Vector7d& tau_command) override;
  double period() const override { return world_.period(); }

  // Re-reads the state from the world (after the world was reset or reconfigured).
  void refreshState();
  MujocoWorld& world() { return world_; }

 private:
  void readState(const Vector7d& actuator_torque);

  MujocoWorld& world_;
  KdlModel model_;
  RobotSimNoise noise_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> unit_normal_{0.0, 1.0};
  RobotState state_;
  Vector7d gravity_ = Vector7d::Zero();
  Jacobian jacobian_ = Jacobian::Zero();
};

}  // namespace robdvt
