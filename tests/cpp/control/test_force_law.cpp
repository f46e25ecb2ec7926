// The paper's force laws (Eq. 2–5) at its parameters, and the baselines.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "robdvt/control/force_law.h"

namespace robdvt {
namespace {

TEST(BoundedBarrierTransform, ConstantsFollowFromKs) {
  const BoundedBarrierTransform transform(0.4, 0.99);
  // By hand: ζ = sqrt((2.97 − sqrt(4 − 3·0.9801)) / 1.98), k_h = atanh(ζ), k_n = 1/(T(ζ) ζ).
  const double zeta = std::sqrt((2.97 - std::sqrt(4.0 - 2.9403)) / 1.98);
  EXPECT_NEAR(transform.zeta(), zeta, 1e-12);
  EXPECT_NEAR(transform.zeta(), 0.989996, 1e-6);
  EXPECT_NEAR(transform.kH(), std::atanh(zeta), 1e-12);
  EXPECT_NEAR(transform.kH(), 2.64646, 1e-5);
  EXPECT_NEAR(transform.kN() * transform.shape(zeta) * zeta, 1.0, 1e-12);
}

TEST(BoundedBarrierTransform, IsOddContinuousAndEqualsTheErrorBeyondKc) {
  const BoundedBarrierTransform transform(0.4, 0.99);
  for (double e = 0.0; e <= 2.0; e += 0.01) {
    EXPECT_NEAR(transform(-e), -transform(e), 1e-15);
  }
  for (double e : {0.4, 0.41, 0.6, 1.0, 5.0, 15.0}) {
    EXPECT_NEAR(transform(e), e, 1e-12);
    EXPECT_NEAR(transform(-e), -e, 1e-12);
  }
  // Continuous, no jump anywhere, including at ±k_c: steps of 1e-6 N change ε by < 1e-5 N.
  double previous = transform(-1.0);
  for (double e = -1.0; e <= 1.0; e += 1e-6) {
    const double value = transform(e);
    ASSERT_LT(std::abs(value - previous), 1e-5) << e;
    previous = value;
  }
  // Inside ±k_c it is softer than the raw error (soft regulation near the target).
  EXPECT_LT(std::abs(transform(0.1)), 0.1);
  EXPECT_EQ(transform(0.0), 0.0);
}

TEST(ForceLaw, ProposedVelocityMatchesHandValues) {
  const ForceLaw law(ForceControllerType::kProposed, ForceLawParams{});
  // Beyond k_c, ε = e: v = −(0.008 + 0.0065) e.
  EXPECT_NEAR(law.velocity(1.0), -0.0145, 1e-12);
  EXPECT_NEAR(law.velocity(-2.0), 0.029, 1e-12);
  // At e = 0.2 N: z = tanh(k_h/2), ε = 0.2 k_n T(z) z, by hand with the constants above.
  const BoundedBarrierTransform transform(0.4, 0.99);
  const double z = std::tanh(transform.kH() * 0.5);
  const double t = (transform.kH() * 0.9801 / 0.4) * (1 - z * z) / std::pow(1 - 0.9801 * z * z, 2);
  const double epsilon = 0.2 * transform.kN() * t * z;
  EXPECT_NEAR(law.velocity(0.2), -0.008 * epsilon - 0.0065 * 0.2, 1e-12);
  EXPECT_EQ(law.velocity(0.0), 0.0);
}

TEST(ForceLaw, BaselinesFollowTheirDefinitions) {
  ForceLawParams params;
  params.fundamental_gain = 0.015;
  const ForceLaw fundamental(ForceControllerType::kFundamental, params);
  EXPECT_NEAR(fundamental.velocity(0.5), -0.0075, 1e-15);
  for (ForceControllerType impedance :
       {ForceControllerType::kImpedance, ForceControllerType::kImpedanceFeedForward}) {
    EXPECT_EQ(ForceLaw(impedance, params).velocity(3.0), 0.0);
    EXPECT_TRUE(isImpedanceController(impedance));
  }
  EXPECT_FALSE(isImpedanceController(ForceControllerType::kConstrained));
}

TEST(ForceLaw, ConstrainedIsTheLogBarrierGradientWithItsOwnGain) {
  const ForceLawParams params;  // k_c 0.4 N, clip 0.38 N, k_b 0.00385 m/s per N
  const ForceLaw constrained(ForceControllerType::kConstrained, params);
  // By hand: v = −k_b e k_c² / (k_c² − e²).
  EXPECT_NEAR(constrained.velocity(0.2), -0.00385 * 0.2 * 0.16 / (0.16 - 0.04), 1e-15);
  EXPECT_NEAR(constrained.velocity(-0.3), 0.00385 * 0.3 * 0.16 / (0.16 - 0.09), 1e-15);
  // Slope k_b at e = 0 (the proposed law's gains play no part).
  EXPECT_NEAR(constrained.velocity(1e-6) / 1e-6, -params.constrained_gain, 1e-9);
  // Clipped at ±0.38 N: every larger error commands what the clip does, which the configured
  // gain makes the approach speed v_0 = 0.015 m/s (config/controller.yaml).
  EXPECT_DOUBLE_EQ(constrained.velocity(1.0), constrained.velocity(5.0));
  EXPECT_NEAR(constrained.velocity(-5.0), 0.015, 1e-5);
  EXPECT_NEAR(constrained.velocity(-0.2), -constrained.velocity(0.2), 1e-15);
  // ∂V/∂e of V = (k_c²/2) ln(k_c² / (k_c² − e²)) by a central difference.
  const auto V = [](double e) { return 0.08 * std::log(0.16 / (0.16 - e * e)); };
  for (double e : {-0.35, -0.1, 0.05, 0.3}) {
    EXPECT_NEAR(logBarrierTransform(e, 0.4, 0.38), (V(e + 1e-7) - V(e - 1e-7)) / 2e-7, 1e-6) << e;
  }
}

TEST(ContactEstablishmentFilter, RisesFrom0To1WithTheDocumentedTimeConstant) {
  ContactFilterParams params;  // f_low 1 N, f_high 2 N, k_α 10 → τ = 1/(10·2) = 50 ms
  ContactEstablishmentFilter filter(params);
  const double dt = 0.001;
  for (int k = 0; k < 100; ++k) filter.update(0.9, dt);  // below f_low: no contact
  EXPECT_EQ(filter.alpha(), 0.0);
  double alpha_at_tau = 0.0;
  for (int k = 1; k <= 1000; ++k) {
    filter.update(3.0, dt);
    if (k == 50) alpha_at_tau = filter.alpha();
  }
  EXPECT_NEAR(alpha_at_tau, 1.0 - std::exp(-1.0), 1e-9);
  EXPECT_NEAR(filter.alpha(), 1.0, 1e-8);
  // Inside [f_low, f_high] the steady state is f / f_high.
  for (int k = 0; k < 1000; ++k) filter.update(1.5, dt);
  EXPECT_NEAR(filter.alpha(), 0.75, 1e-8);
  EXPECT_EQ(ContactEstablishmentFilter::clampForce(0.99, 1.0, 2.0), 0.0);
  EXPECT_EQ(ContactEstablishmentFilter::clampForce(1.5, 1.0, 2.0), 1.5);
  EXPECT_EQ(ContactEstablishmentFilter::clampForce(7.0, 1.0, 2.0), 2.0);
}

TEST(ForceLaw, BlendsTheApproachVelocityWithAlphaAsEq5) {
  EXPECT_DOUBLE_EQ(blendedForceVelocity(0.0, -0.01, 0.015), 0.015);
  EXPECT_DOUBLE_EQ(blendedForceVelocity(1.0, -0.01, 0.015), -0.01);
  EXPECT_DOUBLE_EQ(blendedForceVelocity(0.25, -0.01, 0.015), 0.25 * -0.01 + 0.75 * 0.015);
}

TEST(LandingLaw, SpringLeadPutsAStalledReferenceWhereTheSpringHoldsTheMeasuredForce) {
  // K_z = 1200 N/m holds 5.2 N with the reference 5.2 / 1200 = 4.333 mm deeper than the probe.
  const double k_z = 1200.0;
  const double f_d = 6.0, f_low = 1.0;
  const double probe = 0.0100;  // m along n_z below the path point
  const double z_f = 0.0130;    // the reference only 3 mm ahead: the spring holds 3.6 N
  // Stalled (0.5 mm/s while the law asks 12 mm/s), 5.2 N: the reference jumps to 14.333 mm.
  EXPECT_NEAR(springLeadDepth(z_f, probe, 0.0005, 0.012, 5.2, f_d, f_low, k_z), 0.0100 + 5.2 / 1200.0,
              1e-15);
  EXPECT_NEAR(springLeadDepth(z_f, probe, 0.0005, 0.012, 5.2, f_d, f_low, k_z) - probe, 0.0043333,
              1e-7);
  // Already further ahead than that: unchanged (it never moves the reference out).
  EXPECT_EQ(springLeadDepth(0.0150, probe, 0.0005, 0.012, 5.2, f_d, f_low, k_z), 0.0150);
  // Coasting in faster than the law asks (the law brakes it): unchanged.
  EXPECT_EQ(springLeadDepth(z_f, probe, 0.015, 0.012, 5.2, f_d, f_low, k_z), z_f);
  EXPECT_EQ(springLeadDepth(z_f, probe, 0.012, 0.012, 5.2, f_d, f_low, k_z), z_f);
  // At or above f_d, or not in contact (below f_low): the paper's z_f.
  EXPECT_EQ(springLeadDepth(z_f, probe, 0.0, 0.012, 6.0, f_d, f_low, k_z), z_f);
  EXPECT_EQ(springLeadDepth(z_f, probe, 0.0, 0.012, 6.5, f_d, f_low, k_z), z_f);
  EXPECT_EQ(springLeadDepth(z_f, probe, 0.0, 0.012, 0.99, f_d, f_low, k_z), z_f);
  // Just in contact: f_low counts.
  EXPECT_NEAR(springLeadDepth(probe, probe, 0.0, 0.012, 1.0, f_d, f_low, k_z), probe + 1.0 / 1200.0,
              1e-15);
}

TEST(LandingLaw, NamesAreTheConfigValues) {
  EXPECT_STREQ(landingLawName(LandingLaw::kPaper), "paper");
  EXPECT_STREQ(landingLawName(LandingLaw::kSpringLead), "spring_lead");
}

TEST(TrackingLaw, NamesAreTheConfigValues) {
  EXPECT_STREQ(trackingLawName(TrackingLaw::kPaper), "paper");
  EXPECT_STREQ(trackingLawName(TrackingLaw::kFeedForward), "feed_forward");
}

TEST(TrackingLaw, TheFeedForwardIsTheRateThroughBothSpringsInSeries) {
  // 5 N/s into 1500 N/m tissue through a 1200 N/m spring: 5 (1/1500 + 1/1200) = 7.5 mm/s.
  EXPECT_NEAR(forceRateFeedForward(5.0, 1500.0, 1200.0), 0.0075, 1e-15);
  EXPECT_NEAR(forceRateFeedForward(-2.0, 1000.0, 1000.0), -0.004, 1e-15);
  EXPECT_EQ(forceRateFeedForward(0.0, 1500.0, 1200.0), 0.0);
}

// f = f_0 + k δ on a ramp of the depth, sampled at 1 kHz: the estimate's known answer is k.
double estimateOnARamp(TissueStiffnessEstimator& estimator, double k, double speed, double seconds,
                       double noise, unsigned seed, double f_0 = 0.0) {
  std::mt19937 random(seed);
  std::normal_distribution<double> white(0.0, noise);
  double depth = 0.002;  // m
  for (int tick = 0; tick < static_cast<int>(seconds * 1000); ++tick) {
    depth += speed * 0.001;
    estimator.update(f_0 + k * depth + white(random), depth, 0.001);
  }
  return estimator.stiffness();
}

TEST(TissueStiffnessEstimator, FindsTheStiffnessOfARampFromItsPrior) {
  const StiffnessEstimatorParams params;  // prior 1500 N/m
  TissueStiffnessEstimator estimator(params);
  EXPECT_EQ(estimator.stiffness(), params.prior);
  // Exact data, 6 mm/s for 1 s (6 mm: three memory depths). What is left of the prior then
  // weighs w_0 / (w_0 + v T m) = (0.05 mm)² / ((0.05 mm)² + 60 µm · 2 mm) = 2.0 %: k̂ within
  // 2.5 % of 900 N/m (12 N/m towards the prior).
  EXPECT_NEAR(estimateOnARamp(estimator, 900.0, 0.006, 1.0, 0.0, 1), 900.0, 22.5);
  // With the F/T's 0.02 N white noise per tick, the same ramp on 2500 N/m tissue: within 5 %.
  estimator.reset();
  EXPECT_EQ(estimator.stiffness(), params.prior);
  EXPECT_NEAR(estimateOnARamp(estimator, 2500.0, 0.006, 1.0, 0.02, 2), 2500.0, 125.0);
}

TEST(TissueStiffnessEstimator, KeepsItsEstimateWhileStillAndOutOfContact) {
  TissueStiffnessEstimator estimator(StiffnessEstimatorParams{});
  const double k = estimateOnARamp(estimator, 1000.0, 0.006, 1.0, 0.0, 3);
  // Held still with noise: increments of no depth carry no information.
  std::mt19937 random(4);
  std::normal_distribution<double> white(0.0, 0.02);
  for (int tick = 0; tick < 5000; ++tick) estimator.update(8.0 + white(random), 0.008, 0.001);
  EXPECT_NEAR(estimator.stiffness(), k, 0.02 * k);
  // Out of contact (below f_low): nothing counts, and a jump in depth across it is no increment.
  estimator.update(0.5, 0.0, 0.001);
  estimator.update(0.5, -0.01, 0.001);
  estimator.update(2.0, 0.002, 0.001);
  estimator.update(2.0, 0.002, 0.01);
  EXPECT_NEAR(estimator.stiffness(), k, 0.02 * k);
}

TEST(TissueStiffnessEstimator, StaysWithinItsLimits) {
  StiffnessEstimatorParams params;
  TissueStiffnessEstimator estimator(params);
  EXPECT_NEAR(estimateOnARamp(estimator, 50000.0, 0.006, 1.0, 0.0, 5), params.k_max, 1e-9);
  estimator.reset();
  EXPECT_NEAR(estimateOnARamp(estimator, -500.0, 0.006, 1.0, 0.0, 6, 10.0), params.k_min, 1e-9);
}

}  // namespace
}  // namespace robdvt
