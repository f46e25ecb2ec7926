#include "robdvt/control/path_offset_limiter.h"

namespace robdvt {

bool PathOffsetLimiter::want(const Eigen::Vector2d& offset, std::int64_t clears) {
  if (clears != clears_ || !offset.allFinite()) return false;
  const double norm = offset.norm();
  wanted_ = norm > limits_.max_total ? Eigen::Vector2d(offset * (limits_.max_total / norm)) : offset;
  return true;
}

void PathOffsetLimiter::step(double dt) {
  const Eigen::Vector2d to_go = wanted_ - offset_;
  const double distance = to_go.norm();
  const double reach = limits_.max_rate * dt;
  const Eigen::Vector2d move = distance > reach ? Eigen::Vector2d(to_go * (reach / distance)) : to_go;
  offset_ += move;
  rate_ = dt > 0.0 ? Eigen::Vector2d(move / dt) : Eigen::Vector2d::Zero();
}

void PathOffsetLimiter::clear() {
  offset_.setZero();
  rate_.setZero();
  wanted_.setZero();
  ++clears_;
}

}  // namespace robdvt
