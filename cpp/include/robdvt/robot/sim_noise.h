// Noise and bias of the simulated robot's sensors (MuJoCo backend only).
#pragma once

#include "robdvt/core/types.h"

namespace robdvt {

struct RobotSimNoise {
  double ft_force = 0.02;            // N, 1σ per axis of the F/T force (phantom sensors.ft_noise)
  double ft_torque = 0.002;          // N·m, 1σ per axis of the F/T torque
  double ext_torque = 0.05;          // N·m, 1σ per joint of tau_ext_hat
  Vector7d ext_torque_bias = Vector7d::Zero();  // N·m, constant model error in tau_ext_hat
  unsigned seed = 7;
};

}  // namespace robdvt
