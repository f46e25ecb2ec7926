// The safety filter is the last stage before the robot: no NaN, no torque beyond the Panda's
// limits, no torque step beyond 1000 N·m/s, whatever the control law produced.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "robdvt/control/safety_filter.h"
#include "robdvt/robot/panda_limits.h"

namespace robdvt {
namespace {

SafetyLimits pandaLimits() {
  return SafetyLimits{toVector7d(kPandaTauMax), 1000.0, 0.001};
}

TEST(SafetyFilter, PassesASmallCommandUnchanged) {
  SafetyFilter filter(pandaLimits());
  Vector7d command;
  command << 0.5, -0.3, 0.2, 0.1, -0.05, 0.02, 0.01;
  Vector7d safe;
  EXPECT_EQ(filter.apply(command, safe), SafetyFilter::kNone);
  EXPECT_EQ(safe, command);
}

TEST(SafetyFilter, ReplacesNonFiniteCommandByThePreviousOne) {
  SafetyFilter filter(pandaLimits());
  Vector7d previous = Vector7d::Constant(0.4);
  Vector7d safe;
  filter.apply(previous, safe);
  Vector7d bad = previous;
  bad[3] = std::numeric_limits<double>::quiet_NaN();
  bad[5] = std::numeric_limits<double>::infinity();
  EXPECT_TRUE(filter.apply(bad, safe) & SafetyFilter::kNonFinite);
  EXPECT_TRUE(safe.allFinite());
  EXPECT_EQ(safe, previous);
}

TEST(SafetyFilter, SaturatesToTorqueLimitsAndRateLimitsTheApproach) {
  SafetyFilter filter(pandaLimits());
  const Vector7d huge = Vector7d::Constant(1e4);
  Vector7d safe = Vector7d::Zero();
  Vector7d previous = Vector7d::Zero();
  for (int tick = 0; tick < 200; ++tick) {
    const unsigned flags = filter.apply(tick % 2 ? huge : Vector7d(-huge), safe);
    EXPECT_TRUE(flags & SafetyFilter::kSaturated);
    for (int j = 0; j < kDof; ++j) {
      EXPECT_LE(std::abs(safe[j]), kPandaTauMax[j]);
      EXPECT_LE(std::abs(safe[j] - previous[j]), 1000.0 * 0.001 + 1e-12);  // N·m per 1 ms tick
    }
    previous = safe;
  }
}

TEST(SafetyFilter, ReachesTheLimitAfterTheRateAllows) {
  SafetyFilter filter(pandaLimits());
  Vector7d safe;
  const Vector7d huge = Vector7d::Constant(1e4);
  for (int tick = 0; tick < 87; ++tick) filter.apply(huge, safe);
  EXPECT_NEAR(safe[0], 87.0, 1e-9);   // 87 ticks × 1 N·m per tick
  EXPECT_NEAR(safe[6], 12.0, 1e-9);   // saturated long before
}

}  // namespace
}  // namespace robdvt
