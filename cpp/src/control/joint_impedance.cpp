#include "robdvt/control/joint_impedance.h"

namespace robdvt {

Vector7d jointImpedanceTorque(const Vector7d& q, const Vector7d& dq, const Vector7d& q_desired,
                              const JointImpedanceGains& gains, const Vector7d& coriolis) {
  return gains.stiffness.cwiseProduct(q_desired - q) - gains.damping.cwiseProduct(dq) + coriolis;
}

}  // namespace robdvt
