// The path offset's limiter (control/path_offset_limiter.h): the rate, the total and the clear,
// against answers worked out by hand at the default limits (10 mm/s, 25 mm) and 1 kHz.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "robdvt/control/path_offset_limiter.h"

namespace robdvt {
namespace {

constexpr double kDt = 0.001;  // s

PathOffsetLimits defaults() { return PathOffsetLimits{0.010, 0.025}; }

void run(PathOffsetLimiter& limiter, double seconds) {
  const int ticks = static_cast<int>(std::lround(seconds / kDt));
  for (int k = 0; k < ticks; ++k) limiter.step(kDt);
}

TEST(PathOffsetLimiter, MovesTowardsTheWantedOffsetAtMostItsRate) {
  PathOffsetLimiter limiter(defaults());
  ASSERT_TRUE(limiter.want({0.010, 0.0}, 0));
  run(limiter, 0.5);  // 10 mm/s for 0.5 s: 5 mm of the 10 wanted
  EXPECT_NEAR(limiter.offset().x(), 0.005, 1e-12);
  EXPECT_EQ(limiter.offset().y(), 0.0);
  EXPECT_NEAR(limiter.rate().x(), 0.010, 1e-12);
  run(limiter, 0.5);
  EXPECT_NEAR(limiter.offset().x(), 0.010, 1e-12);
  run(limiter, 0.1);  // arrived: it stays, at rest
  EXPECT_NEAR(limiter.offset().x(), 0.010, 1e-12);
  EXPECT_NEAR(limiter.rate().norm(), 0.0, 1e-9);
}

TEST(PathOffsetLimiter, TheRateBoundsBothAxesTogether) {
  // A diagonal 3-4-5 offset moves along its own direction at 10 mm/s of the 2-norm, not at
  // 10 mm/s per axis (14 mm/s together).
  PathOffsetLimiter limiter(defaults());
  ASSERT_TRUE(limiter.want({0.006, 0.008}, 0));
  run(limiter, 0.5);
  EXPECT_NEAR(limiter.offset().x(), 0.003, 1e-12);
  EXPECT_NEAR(limiter.offset().y(), 0.004, 1e-12);
  EXPECT_NEAR(limiter.rate().norm(), 0.010, 1e-12);
}

TEST(PathOffsetLimiter, AReversedWishNeverStepsFasterThanTheRate) {
  PathOffsetLimiter limiter(defaults());
  ASSERT_TRUE(limiter.want({0.020, 0.0}, 0));
  run(limiter, 1.0);
  ASSERT_NEAR(limiter.offset().x(), 0.010, 1e-12);
  ASSERT_TRUE(limiter.want({-0.020, 0.0}, 0));
  double previous = limiter.offset().x();
  for (int k = 0; k < 4000; ++k) {
    limiter.step(kDt);
    ASSERT_LE(std::abs(limiter.offset().x() - previous), 0.010 * kDt * (1.0 + 1e-9));
    previous = limiter.offset().x();
  }
  EXPECT_NEAR(limiter.offset().x(), -0.020, 1e-12);  // 30 mm back in 3 s, then at rest
}

TEST(PathOffsetLimiter, AWishBeyondTheTotalIsPulledBackOntoItAlongItsDirection) {
  PathOffsetLimiter limiter(defaults());
  ASSERT_TRUE(limiter.want({0.030, 0.040}, 0));  // 50 mm: half of it is allowed
  EXPECT_NEAR(limiter.wanted().x(), 0.015, 1e-15);
  EXPECT_NEAR(limiter.wanted().y(), 0.020, 1e-15);
  for (int k = 0; k < 5000; ++k) {
    limiter.step(kDt);
    ASSERT_LE(limiter.offset().norm(), 0.025 * (1.0 + 1e-12));
  }
  EXPECT_NEAR(limiter.offset().x(), 0.015, 1e-12);  // arrived after 2.5 s
  EXPECT_NEAR(limiter.offset().y(), 0.020, 1e-12);
}

TEST(PathOffsetLimiter, AClearZeroesItAtOnceAndIgnoresWishesSentBeforeIt) {
  PathOffsetLimiter limiter(defaults());
  ASSERT_TRUE(limiter.want({0.010, -0.002}, 0));
  run(limiter, 2.0);
  limiter.clear();
  EXPECT_EQ(limiter.offset(), Eigen::Vector2d::Zero());
  EXPECT_EQ(limiter.wanted(), Eigen::Vector2d::Zero());
  EXPECT_EQ(limiter.rate(), Eigen::Vector2d::Zero());
  EXPECT_EQ(limiter.clears(), 1);
  EXPECT_FALSE(limiter.want({0.010, -0.002}, 0));  // the servo had not seen the clear
  run(limiter, 1.0);
  EXPECT_EQ(limiter.offset(), Eigen::Vector2d::Zero());
  EXPECT_TRUE(limiter.want({0.004, 0.0}, 1));
  run(limiter, 1.0);
  EXPECT_NEAR(limiter.offset().x(), 0.004, 1e-12);
}

TEST(PathOffsetLimiter, ANonFiniteWishIsIgnored) {
  PathOffsetLimiter limiter(defaults());
  ASSERT_TRUE(limiter.want({0.004, 0.0}, 0));
  EXPECT_FALSE(limiter.want({std::numeric_limits<double>::quiet_NaN(), 0.0}, 0));
  EXPECT_FALSE(limiter.want({0.0, std::numeric_limits<double>::infinity()}, 0));
  run(limiter, 1.0);
  EXPECT_NEAR(limiter.offset().x(), 0.004, 1e-12);
  EXPECT_TRUE(limiter.offset().allFinite());
}

}  // namespace
}  // namespace robdvt
