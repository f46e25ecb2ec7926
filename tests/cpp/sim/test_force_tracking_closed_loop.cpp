// Following a changing f_d in contact, with contact.tracking_law paper (Eq. 3–5 alone) and
// feed_forward (ḟ_d fed forward through the estimated tissue stiffness, the hand's push held off
// the tissue): a known answer on the ideal plant, and the clinician's compression–release on the
// virtual fixture of the default plant. The figures each test prints are docs/results.md's.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <vector>

#include "closed_loop_harness.h"

namespace robdvt {
namespace {

using testing::ClosedLoop;

constexpr double kSite = 0.3;  // s where the probe lands

ControllerConfig configWith(TrackingLaw law) {
  ControllerConfig config = loadControllerConfig("config/controller.yaml");
  config.tracking_law = law;
  return config;
}

double mean(const std::vector<double>& values) {
  double sum = 0.0;
  for (double v : values) sum += v;
  return values.empty() ? 0.0 : sum / static_cast<double>(values.size());
}

double maxAbs(const std::vector<double>& values) {
  double worst = 0.0;
  for (double v : values) worst = std::max(worst, std::abs(v));
  return worst;
}

// Lands at 3 N at kSite, then holds the site (SWEEP with s_start = s_end) asking 9 N: f_d ramps
// at approach.max_force_rate. Returns e_f over the ramp's steady part, and the stiffness the
// tissue has under the probe.
struct Ramp {
  std::vector<double> steady_error;  // N, e_f from 0.5 s into the ramp until it ends
  double tissue_stiffness = 0.0;     // N/m, true k_e at the site (ideal plant: linear)
  double estimated_stiffness = 0.0;  // N/m, the controller's k̂_e at the ramp's end
  double rate = 0.0;                 // N/s
};

Ramp rampOnTheIdealPlant(TrackingLaw law) {
  ClosedLoop loop("tests/data/phantoms/default_ideal_plant.yaml", configWith(law));
  Ramp ramp;
  loop.usePlannedPath("tests/data/oracle_path_default.json");
  loop.tare();
  loop.command(ClosedLoop::land(3.0, kSite));
  EXPECT_LT(loop.runUntilDone(30.0), 30.0) << "LAND did not settle";
  loop.run(1.0);
  loop.command(ClosedLoop::sweep(9.0, 0.01, kSite, kSite));
  ramp.rate = loop.config_.approach.max_force_rate;
  const double start = loop.time();
  const double duration = 6.0 / ramp.rate;
  while (loop.time() - start < duration) {
    loop.tick();
    if (loop.time() - start >= 0.5) ramp.steady_error.push_back(loop.status().e_f);
  }
  ramp.tissue_stiffness =
      loop.world_->phantom().spec().arm.stiffness * loop.world_->tissueContact().stiffness_scale;
  ramp.estimated_stiffness = loop.status().tissue_stiffness;
  EXPECT_EQ(loop.status().mode, ExamMode::kSweep);
  return ramp;
}

TEST(ForceTracking, OnARampThePaperLawLagsByItsKnownErrorAndTheFeedForwardRemovesIt) {
  const ControllerConfig config = defaultControllerConfig();
  const Ramp paper = rampOnTheIdealPlant(TrackingLaw::kPaper);
  const Ramp feed = rampOnTheIdealPlant(TrackingLaw::kFeedForward);
  // Known answer: in a steady ramp every spring's deflection grows at ḟ_d / its stiffness, so the
  // reference must move at v = ḟ_d (1/k_e + 1/k_z) and the paper's law sits at the e_f where
  // v_f'(e_f) = v. Beyond ±k_c (checked), v_f' = −(k_mf + k_f) e_f.
  const double k_z = config.contact.stiffness[2];
  const double speed = forceRateFeedForward(paper.rate, paper.tissue_stiffness, k_z);
  const double predicted = -speed / (config.force_law.k_mf + config.force_law.k_f);
  ASSERT_LT(predicted, -config.force_law.k_c);
  const double lag_paper = mean(paper.steady_error);
  const double lag_feed = mean(feed.steady_error);
  std::printf("f_d ramp 3 → 9 N at %.0f N/s on the ideal plant (k_e %.0f N/m, k_z %.0f N/m): "
              "paper law e_f %.3f N (predicted %.3f N), max |e_f| %.3f N; feed-forward e_f %.3f N, "
              "max |e_f| %.3f N, k̂_e %.0f N/m\n",
              paper.rate, paper.tissue_stiffness, k_z, lag_paper, predicted,
              maxAbs(paper.steady_error), lag_feed, maxAbs(feed.steady_error),
              feed.estimated_stiffness);
  EXPECT_NEAR(lag_paper, predicted, 0.05 * std::abs(predicted));
  EXPECT_NEAR(feed.estimated_stiffness, feed.tissue_stiffness, 0.1 * feed.tissue_stiffness);
  EXPECT_LT(std::abs(lag_feed), 0.1 * std::abs(predicted));
  EXPECT_LT(maxAbs(feed.steady_error), 0.2 * maxAbs(paper.steady_error));
}


// Minimum-jerk blend 0 → 1 over `duration` (s).
double minimumJerk(double t, double duration) {
  const double x = std::clamp(t / duration, 0.0, 1.0);
  return x * x * x * (10.0 + x * (-15.0 + 6.0 * x));
}

// The clinician's compression–release on the virtual fixture of the default plant: INTERACT at
// kSite with f_d = 3 N, the pedal held, a hand that presses along the probe axis (a 3.5 N
// minimum-jerk push, 0.4 s up, let go over 0.4 s once f_d is within its coast of 8 N), dwells
// 1 s, lifts likewise back to 3 N and dwells 1 s, twice.
struct Cycles {
  std::vector<double> pressing_error;  // N, e_f while the pedal is held
  double overshoot_above = 0.0;        // N, max (f − f_d) in the dwells after a press
  double overshoot_below = 0.0;        // N, max (f_d − f) in the dwells after a lift
  double max_true_force = 0.0;         // N
};

Cycles cyclesOnTheDefaultPlant(TrackingLaw law) {
  ClosedLoop loop("models/phantoms/default.yaml", configWith(law));
  Cycles cycles;
  loop.usePlannedPath("tests/data/oracle_path_default.json");
  loop.tare();
  loop.command(ClosedLoop::land(3.0, kSite));
  EXPECT_LT(loop.runUntilDone(30.0), 30.0) << "LAND did not settle";
  ExamCommand interact;
  interact.mode = ExamMode::kInteract;
  interact.f_d = 3.0;
  interact.s_start = kSite;
  loop.command(interact);
  auto hand = [&](double duration, const std::function<double(double)>& push,
                  const std::function<bool()>& stop, const std::function<void()>& each) {
    const double start = loop.time();
    const Eigen::Vector3d axis = loop.world_->probePose().orientation * Eigen::Vector3d::UnitZ();
    while (loop.time() - start < duration && !stop()) {
      Vector6d wrench = Vector6d::Zero();
      wrench.head<3>() = push(loop.time() - start) * axis;
      loop.world_->setHandWrench(wrench);
      loop.loop_->notePedal(true, loop.time());
      loop.tick();
      cycles.pressing_error.push_back(loop.status().e_f);
      cycles.max_true_force =
          std::max(cycles.max_true_force, loop.world_->tissueContact().normal_force);
      each();
    }
    loop.world_->setHandWrench(Vector6d::Zero());
  };
  const auto nothing = [] {};
  const auto never = [] { return false; };
  for (int k = 0; k < 200; ++k) {  // the fixture's stiffness ramps in, pedal up
    loop.loop_->notePedal(false, loop.time());
    loop.tick();
  }
  for (int cycle = 0; cycle < 2; ++cycle) {
    for (double target : {8.0, 3.0}) {
      const double sign = target > loop.status().f_d ? 1.0 : -1.0;
      // Push until f_d is within what it gains while the hand lets go (≈ 4 N/s × 0.2 s).
      const double start = loop.time();
      hand(10.0, [&](double t) { return sign * 3.5 * minimumJerk(t, 0.4); },
           [&] { return sign * (target - loop.status().f_d) < 0.8; }, nothing);
      const double let_go = loop.time() - start;
      hand(0.4, [&](double t) { return sign * 3.5 * (1.0 - minimumJerk(t, 0.4)) * minimumJerk(let_go + t, 0.4); },
           never, nothing);
      hand(1.0, [](double) { return 0.0; }, never, [&] {
        const double e = loop.status().e_f;
        if (sign > 0) cycles.overshoot_above = std::max(cycles.overshoot_above, e);
        else cycles.overshoot_below = std::max(cycles.overshoot_below, -e);
      });
    }
  }
  EXPECT_EQ(loop.status().mode, ExamMode::kInteract);
  return cycles;
}

double standardDeviation(const std::vector<double>& values) {
  const double m = mean(values);
  double sum = 0.0;
  for (double v : values) sum += (v - m) * (v - m);
  return values.empty() ? 0.0 : std::sqrt(sum / static_cast<double>(values.size()));
}

TEST(ForceTracking, TheFeedForwardTracksTheClinician_sCompressionOnTheFixture) {
  struct Figures {
    double mean, std, max, above, below;
  };
  Figures figures[2];
  for (TrackingLaw law : kTrackingLaws) {
    const Cycles c = cyclesOnTheDefaultPlant(law);
    std::vector<double> magnitude;
    for (double e : c.pressing_error) magnitude.push_back(std::abs(e));
    Figures& f = figures[law == TrackingLaw::kPaper ? 0 : 1];
    f = {mean(magnitude), standardDeviation(magnitude), maxAbs(magnitude), c.overshoot_above,
         c.overshoot_below};
    std::printf("%s: pressing |e_f| %.3f ± %.3f N, max %.3f N; after a press f − f_d %.3f N max, "
                "after a lift f_d − f %.3f N max; tissue force %.2f N max\n",
                trackingLawName(law), f.mean, f.std, f.max, f.above, f.below, c.max_true_force);
  }
  const Figures& paper = figures[0];
  const Figures& feed = figures[1];
  // The targets for the proposed law while compressing (the paper: 0.35 ± 0.20 N, max
  // 1.05 N): ≤ 0.15 ± 0.10 N, max ≤ 0.5 N, overshoot at release ≤ 0.2 N.
  EXPECT_LE(feed.mean, 0.15);
  EXPECT_LE(feed.std, 0.10);
  EXPECT_LE(feed.max, 0.5);
  EXPECT_LE(feed.above, 0.2);
  EXPECT_LE(feed.below, 0.2);
  // Without it the law lags the pedal's ramp and the hand's push (README: Table I, 0.30 N).
  EXPECT_GT(paper.mean, 2.0 * feed.mean);
  EXPECT_GT(paper.max, 0.5);
}

}  // namespace
}  // namespace robdvt
