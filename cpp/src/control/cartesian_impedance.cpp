#include "robdvt/control/cartesian_impedance.h"

#include <Eigen/Cholesky>

namespace robdvt {

Vector6d criticalDamping(const Vector6d& stiffness, double damping_ratio) {
  return 2.0 * damping_ratio * stiffness.cwiseSqrt();
}

Vector7d criticalDamping(const Vector7d& stiffness, double damping_ratio) {
  return 2.0 * damping_ratio * stiffness.cwiseSqrt();
}

CartesianImpedanceOutput cartesianImpedanceTorque(const CartesianImpedanceInput& input,
                                                  const CartesianImpedanceGains& gains) {
  // Small damping keeps (J Jᵀ)⁻¹ bounded near singularities; 1e-6 is far below any normal J Jᵀ.
  constexpr double kRegularisation = 1e-6;
  const Jacobian& J = *input.jacobian;
  CartesianImpedanceOutput output;
  output.pose_error = poseError(input.current, input.desired);
  const Vector6d wrench = -gains.stiffness.cwiseProduct(output.pose_error) -
                          gains.damping.cwiseProduct(input.twist - input.desired_twist);
  const Matrix6d JJt = J * J.transpose() + kRegularisation * Matrix6d::Identity();
  const Eigen::Matrix<double, 6, kDof> J_transpose_pinv_t = JJt.ldlt().solve(J);
  const Matrix7d nullspace = Matrix7d::Identity() - J.transpose() * J_transpose_pinv_t;
  const Vector7d nullspace_torque =
      gains.nullspace_stiffness.cwiseProduct(input.q_nullspace - input.q) -
      gains.nullspace_damping.cwiseProduct(input.dq);
  output.torque = J.transpose() * wrench + nullspace * nullspace_torque + input.coriolis;
  return output;
}

}  // namespace robdvt
