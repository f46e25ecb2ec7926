#include "robdvt/control/virtual_fixture.h"

#include <algorithm>
#include <cmath>

#include "robdvt/core/low_pass.h"

namespace robdvt {

double deadZone(double f, double d) {
  if (f > d) return f - d;
  if (f < -d) return f + d;
  return 0.0;
}

double pathSpeed(double f_along, const VirtualFixtureParams& params, double speed_limit) {
  const double limited = std::clamp(f_along, -params.path_force_limit, params.path_force_limit);
  const double cap = std::max(0.0, std::min(params.max_path_speed, speed_limit));
  return std::clamp(params.path_gain * deadZone(limited, params.path_dead_zone), -cap, cap);
}

double detentSpeed(double offset, const VirtualFixtureParams& params, double speed_limit) {
  if (std::abs(offset) > params.detent_width) return 0.0;
  const double cap = std::max(0.0, std::min({params.detent_speed, params.max_path_speed, speed_limit}));
  return std::clamp(-offset / params.detent_time, -cap, cap);
}

double desiredForceRate(double f_axial, const VirtualFixtureParams& params) {
  const double limited = std::clamp(f_axial, -params.force_force_limit, params.force_force_limit);
  return params.force_gain * deadZone(limited, params.force_dead_zone);
}

Eigen::Vector3d interactionForce(const Vector6d& O_F_ext_hat_K,
                                 const Eigen::Vector3d& environment_force_P,
                                 const Eigen::Matrix3d& R_B_P) {
  return O_F_ext_hat_K.head<3>() + R_B_P * environment_force_P;
}

void VirtualFixture::reset(double s, double f_d, const Eigen::Vector3d& f_i) {
  s_ = std::clamp(s, 0.0, 1.0);
  f_d_ = std::clamp(f_d, params_.f_min, params_.f_max);
  f_i_ = f_i;
  s_rate_ = 0.0;
  path_speed_ = 0.0;
  f_d_rate_ = 0.0;
}

void VirtualFixture::setDesiredForce(double f_d) {
  f_d_ = std::clamp(f_d, params_.f_min, params_.f_max);
}

void VirtualFixture::setDetent(bool on, double s_site) {
  has_detent_ = on;
  detent_s_ = std::clamp(s_site, 0.0, 1.0);
}

void VirtualFixture::update(const Eigen::Vector3d& f_i, const Eigen::Vector3d& tangent,
                            const Eigen::Vector3d& axis, bool pedal_pressed, double path_length,
                            double speed_limit, double dt) {
  f_i_ += lowPassGain(params_.interaction_bandwidth, dt) * (f_i - f_i_);
  f_d_rate_ = 0.0;
  commanded_speed_ = 0.0;
  if (pedal_pressed) {
    const double rate = robdvt::desiredForceRate(axis.dot(f_i_), params_);
    const double f_d = std::clamp(f_d_ + rate * dt, params_.f_min, params_.f_max);
    f_d_rate_ = (f_d - f_d_) / dt;
    f_d_ = f_d;
  } else if (path_length > 0.0) {
    commanded_speed_ = robdvt::pathSpeed(tangent.dot(f_i_), params_, speed_limit);
    if (commanded_speed_ == 0.0 && has_detent_) {
      commanded_speed_ = detentSpeed((s_ - detent_s_) * path_length, params_, speed_limit);
    }
  }
  // s moves at the commanded speed within the acceleration limit (pedal held: it stops).
  const double dv = params_.max_path_acceleration * dt;
  const double speed = std::clamp(commanded_speed_, path_speed_ - dv, path_speed_ + dv);
  if (path_length > 0.0) {
    const double s = std::clamp(s_ + speed / path_length * dt, 0.0, 1.0);
    s_rate_ = (s - s_) / dt;
    s_ = s;
  } else {
    s_rate_ = 0.0;
  }
  path_speed_ = s_rate_ * path_length;
}

}  // namespace robdvt
