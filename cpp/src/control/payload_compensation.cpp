#include "robdvt/control/payload_compensation.h"

namespace robdvt {

Vector6d environmentWrench(const Vector6d& ft_wrench_S, const Eigen::Matrix3d& R_B_S,
                           const Payload& payload) {
  constexpr double kGravity = 9.81;  // m/s²
  const Eigen::Vector3d weight_S = R_B_S.transpose() * Eigen::Vector3d(0.0, 0.0, -kGravity * payload.mass);
  Vector6d wrench;
  wrench.head<3>() = ft_wrench_S.head<3>() + weight_S;
  wrench.tail<3>() = ft_wrench_S.tail<3>() + payload.com_S.cross(weight_S);
  return wrench;
}

}  // namespace robdvt
