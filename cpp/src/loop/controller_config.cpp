#include "robdvt/loop/controller_config.h"

#include "robdvt/core/yaml_fields.h"

namespace robdvt {
namespace {

constexpr double kDampingRatio = 0.8;  // paper Sec. III-A

ControllerConfig readConfig(const YAML::Node& root, const std::string& source) {
  ControllerConfig config;
  YamlFields fields(root, source, "");
  config.period = fields.number("period", 0.001, 1e-4, 0.01);
  config.tau_rate_max = fields.number("tau_rate_max", 1000.0, 1.0, 1000.0);

  YamlFields hold = fields.child("hold");
  Vector7d hold_stiffness;
  hold_stiffness << 600, 600, 600, 600, 250, 150, 50;
  Vector7d hold_damping;
  hold_damping << 50, 50, 50, 20, 20, 20, 10;
  config.hold.stiffness = hold.numbers("stiffness", hold_stiffness, 0.0, 5000.0);
  config.hold.damping = hold.numbers("damping", hold_damping, 0.0, 500.0);
  hold.rejectUnknown();

  YamlFields move = fields.child("move");
  Vector6d move_stiffness;
  move_stiffness << 1200, 1200, 1200, 90, 90, 90;
  config.move.stiffness = move.numbers("stiffness", move_stiffness, 0.0, 5000.0);
  const double damping_ratio = move.number("damping_ratio", kDampingRatio, 0.1, 2.0);
  config.move.damping = criticalDamping(Vector6d(config.move.stiffness), damping_ratio);
  const double nullspace_stiffness = move.number("nullspace_stiffness", 10.0, 0.0, 200.0);
  config.move.nullspace_stiffness = Vector7d::Constant(nullspace_stiffness);
  config.move.nullspace_damping =
      Vector7d::Constant(move.number("nullspace_damping", 2.0, 0.0, 100.0));
  config.move_limits.max_linear_speed = move.number("max_linear_speed", 0.10, 0.001, 0.25);
  config.move_limits.max_angular_speed = move.number("max_angular_speed", 0.5, 0.01, 2.0);
  config.move_limits.min_duration = move.number("min_duration", 0.5, 0.0, 10.0);
  move.rejectUnknown();

  YamlFields noise = fields.child("sim_noise");
  config.sim_noise.ft_torque = noise.number("ft_torque", 0.002, 0.0, 1.0);
  config.sim_noise.ext_torque = noise.number("ext_torque", 0.05, 0.0, 5.0);
  config.sim_noise.ext_torque_bias =
      noise.numbers("ext_torque_bias", Vector7d::Zero(), -10.0, 10.0);
  config.sim_noise.seed = static_cast<unsigned>(noise.number("seed", 7, 0, 4294967295.0));
  noise.rejectUnknown();

  fields.rejectUnknown();
  return config;
}

}  // namespace

ControllerConfig defaultControllerConfig() { return readConfig(YAML::Node(), "defaults"); }

ControllerConfig loadControllerConfig(const std::string& path) {
  return readConfig(loadYamlFile(path), path);
}

}  // namespace robdvt
