// The virtual fixture's laws (paper Eq. 7–8, control/virtual_fixture.h) on known answers: the
// dead zone, the force limits, the speed caps, the integration bounds of s and f_d, the pedal's
// switch between them, and the low-pass of the interaction force.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "robdvt/control/virtual_fixture.h"

namespace robdvt {
namespace {

constexpr double kDt = 0.001;          // s
constexpr double kPathLength = 0.25;   // m, s_N
const Eigen::Vector3d kTangent = Eigen::Vector3d::UnitY();  // along the path, B
const Eigen::Vector3d kAxis = -Eigen::Vector3d::UnitZ();    // probe axis into the skin, B

VirtualFixtureParams authors() { return VirtualFixtureParams{}; }

// The authors' laws without the acceleration limit of the speed s moves at.
VirtualFixtureParams unslewed() {
  VirtualFixtureParams p;
  p.max_path_acceleration = 1e9;
  return p;
}

TEST(DeadZone, IsZeroInsideAndShiftedOutsideContinuouslyAndOdd) {
  EXPECT_EQ(deadZone(0.0, 1.0), 0.0);
  EXPECT_EQ(deadZone(0.999, 1.0), 0.0);
  EXPECT_EQ(deadZone(-1.0, 1.0), 0.0);
  EXPECT_DOUBLE_EQ(deadZone(1.5, 1.0), 0.5);
  EXPECT_DOUBLE_EQ(deadZone(-2.25, 1.0), -1.25);
  EXPECT_NEAR(deadZone(1.0 + 1e-9, 1.0), 0.0, 1e-8);  // continuous at the edge
  for (double f : {0.3, 1.7, 4.2}) EXPECT_DOUBLE_EQ(deadZone(-f, 1.5), -deadZone(f, 1.5));
  EXPECT_DOUBLE_EQ(deadZone(0.7, 0.0), 0.7);  // no dead zone: the identity
}

TEST(PathSpeed, FollowsEq7WithItsLimitAndBothCaps) {
  VirtualFixtureParams p = authors();
  p.max_path_speed = 1.0;  // out of the way
  EXPECT_EQ(pathSpeed(0.9, p, 1.0), 0.0);                   // below d_x = 1 N
  EXPECT_DOUBLE_EQ(pathSpeed(1.25, p, 1.0), 0.07 * 0.25);   // 17.5 mm/s
  EXPECT_DOUBLE_EQ(pathSpeed(-2.0, p, 1.0), -0.07);         // backwards along the path
  EXPECT_DOUBLE_EQ(pathSpeed(30.0, p, 1.0), 0.07 * 3.5);    // f limited to 4.5 N first
  p.max_path_speed = 0.02;
  EXPECT_DOUBLE_EQ(pathSpeed(2.0, p, 1.0), 0.02);           // the configured cap
  EXPECT_DOUBLE_EQ(pathSpeed(-2.0, p, 1.0), -0.02);
  EXPECT_DOUBLE_EQ(pathSpeed(2.0, p, 0.009), 0.009);        // the plan's profile, slower
  EXPECT_EQ(pathSpeed(2.0, p, 0.0), 0.0);
}

TEST(DesiredForceRate, FollowsEq8WithItsLimit) {
  const VirtualFixtureParams p = authors();
  EXPECT_EQ(desiredForceRate(1.5, p), 0.0);            // d_z = 1.5 N
  EXPECT_EQ(desiredForceRate(-1.4, p), 0.0);
  EXPECT_DOUBLE_EQ(desiredForceRate(2.5, p), 2.0);     // 2 N/s per N beyond it
  EXPECT_DOUBLE_EQ(desiredForceRate(-3.0, p), -3.0);   // lifting the handle lowers f_d
  EXPECT_DOUBLE_EQ(desiredForceRate(40.0, p), 5.0);    // limited to 4 N: at most 5 N/s
  EXPECT_DOUBLE_EQ(desiredForceRate(-40.0, p), -5.0);
}

TEST(InteractionForce, IsTheEstimateMinusWhatTheTissueExplains) {
  // The hand pushes with h; the tissue pushes the robot back with −R f_env,P; the estimate sees
  // both, the F/T sensor the tissue only.
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::Vector3d hand(1.5, -0.4, 2.0);
  const Eigen::Vector3d environment_P(0.2, -0.1, 6.0);  // the probe presses 6 N along z_P
  Vector6d estimate = Vector6d::Zero();
  estimate.head<3>() = hand - R * environment_P;
  estimate.tail<3>() << 0.3, 0.1, -0.2;  // torques play no part
  const Eigen::Vector3d f_i = interactionForce(estimate, environment_P, R);
  EXPECT_NEAR((f_i - hand).norm(), 0.0, 1e-12);
}

TEST(VirtualFixture, TheFilterIsFirstOrderAtItsBandwidth) {
  VirtualFixture fixture(authors());
  fixture.reset(0.5, 4.0, Eigen::Vector3d::Zero());
  const Eigen::Vector3d step(0.0, 0.0, 0.6);  // along −z_B: below every dead zone
  const int n = 32;
  for (int k = 0; k < n; ++k) fixture.update(step, kTangent, kAxis, false, kPathLength, 1.0, kDt);
  // Sampled exactly: 1 − exp(−2π · 5 Hz · n · dt).
  EXPECT_NEAR(fixture.filteredForce().z(), 0.6 * (1.0 - std::exp(-2.0 * M_PI * 5.0 * n * kDt)), 1e-12);
  EXPECT_EQ(fixture.s(), 0.5);
  EXPECT_EQ(fixture.desiredForce(), 4.0);
}

TEST(VirtualFixture, BelowTheDeadZoneNothingMoves) {
  VirtualFixture fixture(authors());
  const Eigen::Vector3d push = 0.99 * kTangent + 1.49 * kAxis;
  fixture.reset(0.3, 5.0, push);
  for (bool pedal : {false, true}) {
    for (int k = 0; k < 2000; ++k) fixture.update(push, kTangent, kAxis, pedal, kPathLength, 1.0, kDt);
  }
  EXPECT_EQ(fixture.s(), 0.3);
  EXPECT_EQ(fixture.desiredForce(), 5.0);
}

TEST(VirtualFixture, ASteadyPushMovesSAtEq7sSpeedAndTheSpeedIsReported) {
  VirtualFixtureParams p = unslewed();
  p.max_path_speed = 0.03;
  VirtualFixture fixture(p);
  const Eigen::Vector3d push = 1.25 * kTangent;  // 0.07 · 0.25 = 17.5 mm/s
  fixture.reset(0.2, 4.0, push);
  for (int k = 0; k < 1000; ++k) fixture.update(push, kTangent, kAxis, false, kPathLength, 1.0, kDt);
  EXPECT_NEAR(fixture.s(), 0.2 + 0.0175 * 1.0 / kPathLength, 1e-9);
  EXPECT_NEAR(fixture.pathSpeed(), 0.0175, 1e-12);
  EXPECT_NEAR(fixture.sRate(), 0.0175 / kPathLength, 1e-12);
  // A push against the tangent goes back.
  fixture.reset(0.2, 4.0, -push);
  fixture.update(-push, kTangent, kAxis, false, kPathLength, 1.0, kDt);
  EXPECT_LT(fixture.s(), 0.2);
}

TEST(VirtualFixture, SStaysWithinTheEndsOfThePath) {
  VirtualFixture fixture(unslewed());
  const Eigen::Vector3d push = 4.0 * kTangent;
  fixture.reset(0.999, 4.0, push);
  for (int k = 0; k < 500; ++k) fixture.update(push, kTangent, kAxis, false, kPathLength, 1.0, kDt);
  EXPECT_EQ(fixture.s(), 1.0);
  EXPECT_EQ(fixture.sRate(), 0.0);   // stopped at the end, not still "moving"
  EXPECT_EQ(fixture.pathSpeed(), 0.0);
  fixture.reset(0.001, 4.0, -push);
  for (int k = 0; k < 500; ++k) fixture.update(-push, kTangent, kAxis, false, kPathLength, 1.0, kDt);
  EXPECT_EQ(fixture.s(), 0.0);
  fixture.reset(1.7, 4.0, Eigen::Vector3d::Zero());
  EXPECT_EQ(fixture.s(), 1.0);
}

TEST(VirtualFixture, TheDesiredForceStaysWithinItsBounds) {
  const VirtualFixtureParams p = authors();
  VirtualFixture fixture(p);
  const Eigen::Vector3d press = 30.0 * kAxis;  // however hard: 5 N/s at most
  fixture.reset(0.5, 11.0, press);
  for (int k = 0; k < 100; ++k) fixture.update(press, kTangent, kAxis, true, kPathLength, 1.0, kDt);
  EXPECT_NEAR(fixture.desiredForce(), 11.5, 1e-9);
  EXPECT_NEAR(fixture.desiredForceRate(), 5.0, 1e-9);
  for (int k = 0; k < 5000; ++k) fixture.update(press, kTangent, kAxis, true, kPathLength, 1.0, kDt);
  EXPECT_EQ(fixture.desiredForce(), p.f_max);
  EXPECT_EQ(fixture.desiredForceRate(), 0.0);
  for (int k = 0; k < 10000; ++k) fixture.update(-press, kTangent, kAxis, true, kPathLength, 1.0, kDt);
  EXPECT_EQ(fixture.desiredForce(), p.f_min);
  fixture.reset(0.5, 40.0, Eigen::Vector3d::Zero());
  EXPECT_EQ(fixture.desiredForce(), p.f_max);
}

TEST(VirtualFixture, ThePedalSwitchesBetweenMovingSAndChangingTheForce) {
  VirtualFixture fixture(unslewed());
  const Eigen::Vector3d push = 3.0 * kTangent + 3.0 * kAxis;  // both beyond their dead zones
  fixture.reset(0.4, 4.0, push);
  for (int k = 0; k < 200; ++k) fixture.update(push, kTangent, kAxis, true, kPathLength, 1.0, kDt);
  EXPECT_EQ(fixture.s(), 0.4);                         // pedal held: s holds
  EXPECT_NEAR(fixture.desiredForce(), 4.0 + 0.2 * 3.0, 1e-9);  // 2·(3 − 1.5) N/s for 0.2 s
  const double f_d = fixture.desiredForce();
  for (int k = 0; k < 200; ++k) fixture.update(push, kTangent, kAxis, false, kPathLength, 1.0, kDt);
  EXPECT_EQ(fixture.desiredForce(), f_d);              // released: f_d holds
  EXPECT_NEAR(fixture.s(), 0.4 + 0.2 * 0.02 / kPathLength, 1e-9);  // at the 20 mm/s cap
}

TEST(VirtualFixture, TheSpeedOfSFollowsEq7WithinTheAccelerationLimit) {
  const VirtualFixtureParams p = authors();  // 0.1 m/s²: 0.2 s from rest to the 20 mm/s cap
  VirtualFixture fixture(p);
  const Eigen::Vector3d push = 3.0 * kTangent;
  fixture.reset(0.2, 4.0, push);
  for (int k = 0; k < 100; ++k) fixture.update(push, kTangent, kAxis, false, kPathLength, 1.0, kDt);
  EXPECT_NEAR(fixture.commandedSpeed(), p.max_path_speed, 1e-12);
  EXPECT_NEAR(fixture.pathSpeed(), 100 * p.max_path_acceleration * kDt, 1e-9);  // 10 mm/s after 0.1 s
  for (int k = 0; k < 100; ++k) fixture.update(push, kTangent, kAxis, false, kPathLength, 1.0, kDt);
  EXPECT_NEAR(fixture.pathSpeed(), p.max_path_speed, 1e-9);
  // s covered ½ a t² over the ramp: 1 mm in 0.2 s.
  EXPECT_NEAR((fixture.s() - 0.2) * kPathLength, 0.5 * p.max_path_acceleration * 0.2 * 0.2, 2e-5);
  // Let go, or hold the pedal: the speed comes down within the same limit, s stops.
  const Eigen::Vector3d none = Eigen::Vector3d::Zero();
  fixture.update(none, kTangent, kAxis, true, kPathLength, 1.0, kDt);
  EXPECT_EQ(fixture.commandedSpeed(), 0.0);
  EXPECT_NEAR(fixture.pathSpeed(), p.max_path_speed - p.max_path_acceleration * kDt, 1e-9);
  for (int k = 0; k < 300; ++k) fixture.update(none, kTangent, kAxis, false, kPathLength, 1.0, kDt);
  EXPECT_EQ(fixture.pathSpeed(), 0.0);
}

TEST(DetentSpeed, PullsTowardsTheSiteWithinItsWidthAndCaps) {
  const VirtualFixtureParams p = authors();  // 3 mm wide, 5 mm/s, 0.1 s
  EXPECT_EQ(detentSpeed(0.0, p, 1.0), 0.0);
  EXPECT_NEAR(detentSpeed(0.0002, p, 1.0), -0.002, 1e-15);  // 0.2 mm / 0.1 s, towards the site
  EXPECT_NEAR(detentSpeed(-0.0002, p, 1.0), 0.002, 1e-15);
  EXPECT_NEAR(detentSpeed(0.002, p, 1.0), -p.detent_speed, 1e-15);  // capped at 5 mm/s
  EXPECT_NEAR(detentSpeed(0.002, p, 0.003), -0.003, 1e-15);          // and by the plan's profile
  EXPECT_EQ(detentSpeed(0.0031, p, 1.0), 0.0);                       // beyond its width
  VirtualFixtureParams none = p;
  none.detent_width = 0.0;
  EXPECT_EQ(detentSpeed(0.001, none, 1.0), 0.0);
}

TEST(VirtualFixture, ADetentLeavesAnIdleHandsProbeOnItsSiteAndAPushGoesThrough) {
  const VirtualFixtureParams p = authors();
  VirtualFixture fixture(p);
  const double site = 0.5;
  const double off = 0.002 / kPathLength;  // 2 mm past the site
  fixture.reset(site + off, 4.0, Eigen::Vector3d::Zero());
  const Eigen::Vector3d idle = 0.8 * kTangent;  // inside the 1 N dead zone
  for (int k = 0; k < 1000; ++k) fixture.update(idle, kTangent, kAxis, false, kPathLength, 1.0, kDt);
  EXPECT_EQ(fixture.s(), site + off);  // no detent: the dead zone holds s
  fixture.setDetent(true, site);
  EXPECT_TRUE(fixture.hasDetent());
  double fastest = 0.0;
  for (int k = 0; k < 1500; ++k) {
    fixture.update(idle, kTangent, kAxis, false, kPathLength, 1.0, kDt);
    fastest = std::max(fastest, std::abs(fixture.pathSpeed()));
  }
  EXPECT_NEAR((fixture.s() - site) * kPathLength, 0.0, 1e-5);  // on the site within 10 µm
  EXPECT_LE(fastest, p.detent_speed + 1e-12);
  // The pedal held: s stays where it is, detent or not.
  fixture.reset(site + off, 4.0, Eigen::Vector3d::Zero());
  for (int k = 0; k < 1000; ++k) fixture.update(idle, kTangent, kAxis, true, kPathLength, 1.0, kDt);
  EXPECT_EQ(fixture.s(), site + off);
  // A push beyond the dead zone moves s through the detent by Eq. 7.
  fixture.reset(site, 4.0, Eigen::Vector3d::Zero());
  const Eigen::Vector3d push = 1.5 * kTangent;
  for (int k = 0; k < 1000; ++k) fixture.update(push, kTangent, kAxis, false, kPathLength, 1.0, kDt);
  EXPECT_GT((fixture.s() - site) * kPathLength, 0.01);  // 35 mm/s asked, 20 mm/s cap, 1 s
  // Off: reset() keeps the detent, setDetent(false) removes it.
  fixture.setDetent(false, site);
  fixture.reset(site + off, 4.0, Eigen::Vector3d::Zero());
  for (int k = 0; k < 1000; ++k) fixture.update(idle, kTangent, kAxis, false, kPathLength, 1.0, kDt);
  EXPECT_EQ(fixture.s(), site + off);
}

}  // namespace
}  // namespace robdvt
