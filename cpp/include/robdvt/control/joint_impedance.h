// Joint impedance about a fixed configuration (HOLD mode). Pure law, real-time safe.
// Output: joint torque WITHOUT gravity (the robot adds g(q)), N·m.
#pragma once

#include "robdvt/core/types.h"

namespace robdvt {

struct JointImpedanceGains {
  Vector7d stiffness;  // N·m/rad
  Vector7d damping;    // N·m·s/rad
};

// tau = K (q_d − q) − D dq + c(q, dq), where c is the Coriolis/centrifugal torque.
Vector7d jointImpedanceTorque(const Vector7d& q, const Vector7d& dq, const Vector7d& q_desired,
                              const JointImpedanceGains& gains, const Vector7d& coriolis);

}  // namespace robdvt
