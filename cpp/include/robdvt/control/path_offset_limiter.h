// The limiter of the scan path's offset (the ultrasound servo's PATH_OFFSET), in the controller
// itself: whatever the commander asks, the offset u = (lateral, depth) of the path frame (m) that
// the contact modes apply
//   moves towards the wanted offset at most max_rate (m/s, the 2-norm of u̇), and
//   stays within max_total (m, the 2-norm of u): a wanted offset beyond it is pulled back onto
//   that circle along its own direction;
// clear() (a new path model, a RETRACT) sets it and the wanted offset to zero at once and counts
// the clear: a wanted offset given for an earlier count is ignored (it was sent before the clear).
// Pure, fixed-size, real-time safe.
#pragma once

#include <cstdint>

#include <Eigen/Core>

namespace robdvt {

struct PathOffsetLimits {
  double max_rate = 0.010;   // m/s
  double max_total = 0.025;  // m
};

class PathOffsetLimiter {
 public:
  explicit PathOffsetLimiter(const PathOffsetLimits& limits) : limits_(limits) {}

  // The offset wanted from now on, for the clear count `clears` it was sent after; false (and
  // ignored) when that is not this limiter's count. Non-finite offsets are the bridge's to refuse;
  // here one is ignored too (returns false).
  bool want(const Eigen::Vector2d& offset, std::int64_t clears);
  // One control period dt (s): the applied offset moves towards the wanted one.
  void step(double dt);
  void clear();

  const Eigen::Vector2d& offset() const { return offset_; }  // m: lateral, depth
  const Eigen::Vector2d& rate() const { return rate_; }      // m/s, of the last step
  const Eigen::Vector2d& wanted() const { return wanted_; }  // m, within max_total
  std::int64_t clears() const { return clears_; }
  const PathOffsetLimits& limits() const { return limits_; }

 private:
  PathOffsetLimits limits_;
  Eigen::Vector2d offset_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d rate_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d wanted_ = Eigen::Vector2d::Zero();
  std::int64_t clears_ = 0;
};

}  // namespace robdvt
