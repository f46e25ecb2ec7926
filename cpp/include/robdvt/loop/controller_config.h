// Typed controller parameters (config/controller.yaml), loaded and validated once at start-up.
// Every field has a default; the defaults are the values in config/controller.yaml.
#pragma once

#include <string>

#include "robdvt/control/cartesian_impedance.h"
#include "robdvt/control/joint_impedance.h"
#include "robdvt/control/motion_reference.h"
#include "robdvt/robot/sim_noise.h"

namespace robdvt {

struct ControllerConfig {
  double period = 0.001;                   // s, control tick
  JointImpedanceGains hold;                // HOLD: joint impedance about the held configuration
  CartesianImpedanceGains move;            // MOVE: Cartesian impedance of P + null space
  MotionLimits move_limits;                // MOVE reference limits
  double tau_rate_max = 1000.0;            // N·m/s, safety filter (Franka's limit)
  RobotSimNoise sim_noise;                 // simulated sensor noise (backend only); the F/T
                                           // force noise comes from the phantom spec
};

ControllerConfig defaultControllerConfig();

// Throws ConfigError naming the file and field on any bad value or unknown field.
ControllerConfig loadControllerConfig(const std::string& path);

}  // namespace robdvt
