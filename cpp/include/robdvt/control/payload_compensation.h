// F/T sensor payload (gravity) compensation: from the raw wrench the sensor applies to the probe
// to the wrench the probe applies to its environment. Pure, real-time safe.
#pragma once

#include "robdvt/core/types.h"

namespace robdvt {

struct Payload {
  double mass = 0.0;                                // kg, everything beyond the sensor
  Eigen::Vector3d com_S = Eigen::Vector3d::Zero();  // m, its centre of mass in S
};

// Quasi-static: sensor wrench + payload weight = wrench on the environment, all in S.
// R_B_S: sensor orientation in B; gravity along −z_B (9.81 m/s²). The contact force of docs/design.md
// is the z component when S and P share axes (they do in models/panda).
Vector6d environmentWrench(const Vector6d& ft_wrench_S, const Eigen::Matrix3d& R_B_S,
                           const Payload& payload);

}  // namespace robdvt
