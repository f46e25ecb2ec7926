// INTERACT, the 6D path virtual fixture, on the simulated world: a hand on the probe's handle
// (MujocoWorld::setHandWrench: above the F/T sensor, felt by the joint torques) and the foot
// pedal (ControlLoop::notePedal), on the realistic default plant unless a test says otherwise.
// The figures each test prints are docs/results.md's.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>

#include "closed_loop_harness.h"
#include "robdvt/loop/faults.h"

namespace robdvt {
namespace {

using testing::ClosedLoop;

constexpr double kForce = 4.0;   // N, the fixture's starting f_d
constexpr double kSite = 0.25;   // s where the probe lands

// Minimum-jerk blend 0 → 1 over `duration` (s) from t = 0.
double minimumJerk(double t, double duration) {
  const double x = std::clamp(t / duration, 0.0, 1.0);
  return x * x * x * (10.0 + x * (-15.0 + 6.0 * x));
}

class InteractTest : public ::testing::Test {
 protected:
  explicit InteractTest(const std::string& phantom = "models/phantoms/default.yaml")
      : loop_(phantom) {}

  void SetUp() override {
    loop_.usePlannedPath("tests/data/oracle_path_default.json");
    loop_.tare();  // the F/T's initial bias, zeroed in free space as every workflow does
    loop_.command(ClosedLoop::land(kForce, kSite));
    ASSERT_LT(loop_.runUntilDone(30.0), 30.0) << "LAND did not settle";
    ExamCommand interact;
    interact.mode = ExamMode::kInteract;
    interact.f_d = kForce;
    interact.s_start = kSite;
    loop_.command(interact);
    ASSERT_EQ(loop_.status().mode, ExamMode::kInteract);
    EXPECT_TRUE(loop_.status().motion_done) << "taken over in contact, not landing again";
    loop_.run(1.0);  // the fixture's stiffness ramps in
  }

  // The frame of the path at the probe: tangent t (towards s = 1), probe axis n, across y = n × t.
  struct PathFrame {
    Eigen::Vector3d tangent, axis, across;
  };
  PathFrame frameHere() const {
    const PathSample sample = loop_.loop_->plan().sample(loop_.status().s);
    PathFrame frame;
    frame.tangent = sample.position_ds.normalized();
    frame.axis = loop_.world_->probePose().orientation * Eigen::Vector3d::UnitZ();
    frame.across = frame.axis.cross(frame.tangent).normalized();
    return frame;
  }

  // The true probe position's distance from the path across its probe axis, m.
  double offPath() const {
    const Eigen::Vector3d p = loop_.world_->probePose().position;
    const PathClosestPoint nearest = loop_.path_.closestPoint(p);
    const Eigen::Vector3d n = loop_.loop_->plan().orientation(nearest.s) * Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d offset = p - nearest.position;
    return (offset - n * n.dot(offset)).norm();
  }

  // What the pedal says every tick: held, released, or nothing at all.
  enum class Pedal { kHeld, kReleased, kSilent };

  // Ticks for `duration` s with the hand force `force(t)` (N, B, t from the start) on the handle
  // and the pedal; `each` runs after every tick.
  void push(double duration, const std::function<Eigen::Vector3d(double)>& force, Pedal pedal,
            const std::function<void()>& each = [] {}) {
    const double start = loop_.time();
    while (loop_.time() - start < duration && loop_.status().mode == ExamMode::kInteract) {
      Vector6d wrench = Vector6d::Zero();
      wrench.head<3>() = force(loop_.time() - start);
      loop_.world_->setHandWrench(wrench);
      if (pedal != Pedal::kSilent) loop_.loop_->notePedal(pedal == Pedal::kHeld, loop_.time());
      loop_.tick();
      each();
    }
    loop_.world_->setHandWrench(Vector6d::Zero());
  }

  const VirtualFixtureParams& fixture() const { return loop_.config_.interact.fixture; }

  ClosedLoop loop_;
};

class InteractIdealPlantTest : public InteractTest {
 protected:
  InteractIdealPlantTest() : InteractTest("tests/data/phantoms/default_ideal_plant.yaml") {}
};

TEST_F(InteractTest, APushBelowTheDeadZoneDoesNotMoveS) {
  const PathFrame frame = frameHere();
  const double s = loop_.status().s;
  const Eigen::Vector3d start = loop_.world_->probePose().position;
  double moved = 0.0;
  // 80 % of the 1 N dead zone, smoothly on and held; the estimate's floor at rest is 0.24 N peak.
  push(4.0, [&](double t) { return 0.8 * fixture().path_dead_zone * minimumJerk(t, 0.5) * frame.tangent; },
       Pedal::kReleased, [&] { moved = std::max(moved, (loop_.world_->probePose().position - start).norm()); });
  std::printf("push of 0.8 N along the path for 4 s: s moved by %.2e, the probe by %.3f mm\n",
              loop_.status().s - s, moved * 1e3);
  EXPECT_EQ(loop_.status().s, s);
  EXPECT_LT(moved, 0.0005);  // the spring's give under 0.8 N plus the force loop, not a motion
}

// The speed along the path of the true probe over [from, to] s after a push began, m/s.
struct SpeedWindow {
  double from, to;
  double s_from = -1.0, t_from = 0.0, s_to = -1.0, t_to = 0.0;
  void record(double elapsed, double t, double s) {
    if (s_from < 0.0 && elapsed >= from) s_from = s, t_from = t;
    if (s_to < 0.0 && elapsed >= to) s_to = s, t_to = t;
  }
  double speed(double path_length) const { return (s_to - s_from) * path_length / (t_to - t_from); }
};

TEST_F(InteractIdealPlantTest, ASteadyPushMovesTheProbeAlongThePathAtEq7sSpeed) {
  // 1.25 N: 0.07 m/s/N × (1.25 − 1.0) N = 17.5 mm/s, under the 20 mm/s cap. The ideal plant's
  // estimate is exact, so the known answer is Eq. 7's.
  const double force = 1.25;
  const double predicted = fixture().path_gain * (force - fixture().path_dead_zone);
  ASSERT_LT(predicted, fixture().max_path_speed);
  const double path_length = loop_.path_.pathLength();
  for (double s = kSite; s < kSite + 2.0 * predicted / path_length; s += 0.01) {
    ASSERT_GE(loop_.loop_->plan().speedLimitAt(s), predicted) << "the plan's profile is slower at " << s;
  }
  PathFrame now = frameHere();
  SpeedWindow window{0.8, 1.8};
  const double start = loop_.time();
  double max_off = 0.0;
  push(1.8, [&](double t) { return force * minimumJerk(t, 0.3) * now.tangent; }, Pedal::kReleased, [&] {
    now = frameHere();
    window.record(loop_.time() - start, loop_.time(),
                  loop_.path_.closestPoint(loop_.world_->probePose().position).s);
    max_off = std::max(max_off, offPath());
  });
  const double speed = window.speed(path_length);
  std::printf("steady push of %.2f N along the path (ideal plant): %.2f mm/s, Eq. 7 predicts %.2f "
              "mm/s; %.3f mm off the path at most\n", force, speed * 1e3, predicted * 1e3, max_off * 1e3);
  EXPECT_NEAR(speed, predicted, 0.03 * predicted);
  EXPECT_LT(max_off, 0.001);
}

TEST_F(InteractTest, AFirmPushMovesTheProbeAtTheSpeedCapOnTheDefaultPlant) {
  // 2 N: Eq. 7 asks 70 mm/s, the cap allows 20 mm/s; the estimate's friction residual while the
  // probe moves (≤ 0.9 N, test_plant_estimate) leaves the push beyond the cap's 1.29 N.
  const double force = 2.0;
  const double cap = fixture().max_path_speed;
  const double path_length = loop_.path_.pathLength();
  for (double s = kSite; s < kSite + 2.5 * cap / path_length; s += 0.01) {
    ASSERT_GE(loop_.loop_->plan().speedLimitAt(s), cap) << "the plan's profile is slower at " << s;
  }
  PathFrame now = frameHere();
  SpeedWindow window{0.8, 1.8};
  const double start = loop_.time();
  double max_speed = 0.0, max_off = 0.0, max_error = 0.0;
  push(1.8, [&](double t) { return force * minimumJerk(t, 0.3) * now.tangent; }, Pedal::kReleased, [&] {
    now = frameHere();
    window.record(loop_.time() - start, loop_.time(),
                  loop_.path_.closestPoint(loop_.world_->probePose().position).s);
    max_speed = std::max(max_speed, loop_.world_->probeTwist().head<3>().norm());
    max_off = std::max(max_off, offPath());
    if (loop_.time() - start > 0.5) max_error = std::max(max_error, std::abs(loop_.status().e_f));
  });
  const double speed = window.speed(path_length);
  std::printf("firm push of %.1f N along the path: %.2f mm/s along it (cap %.0f mm/s), probe speed "
              "%.2f mm/s max (bumps and turns of the path included), %.3f mm off the path, |e_f| %.3f N max\n", force, speed * 1e3,
              cap * 1e3, max_speed * 1e3, max_off * 1e3, max_error);
  EXPECT_NEAR(speed, cap, 0.03 * cap);
  EXPECT_LT(max_speed, loop_.config_.safety.max_contact_probe_speed);
  EXPECT_LT(max_off, 0.001);
}

TEST_F(InteractTest, ATenNewtonPushAcrossThePathMovesTheProbeOffItByLessThanAMillimetre) {
  const double s = loop_.status().s;
  const PathFrame frame = frameHere();
  const double stiffness = loop_.config_.interact.gains.stiffness[1];
  double max_off = 0.0;
  for (double sign : {1.0, -1.0}) {
    push(2.5, [&](double t) { return sign * 10.0 * minimumJerk(t, 0.5) * frame.across; }, Pedal::kReleased,
         [&] { max_off = std::max(max_off, offPath()); });
    push(1.0, [](double) { return Eigen::Vector3d::Zero(); }, Pedal::kReleased);
  }
  std::printf("10 N pushed across the path, both ways: %.3f mm off it at most (K across = %.0f N/m: "
              "10 N / K = %.3f mm); s moved by %.2e\n", max_off * 1e3, stiffness, 10.0 / stiffness * 1e3,
              loop_.status().s - s);
  EXPECT_EQ(loop_.status().mode, ExamMode::kInteract);
  EXPECT_LT(max_off, 0.001);
  EXPECT_EQ(loop_.status().s, s);  // nothing of it along the path
}

TEST_F(InteractTest, PedalCyclesReachTheCommandedForceAndItHoldsOnceReleased) {
  // A hand that presses until f_d reaches 8 N, lets go, lifts until f_d is back at 3 N, twice,
  // then releases the pedal.
  const PathFrame frame = frameHere();
  const double s = loop_.status().s;
  double reached_high = 0.0, reached_low = 1e9, max_true_force = 0.0;
  for (int cycle = 0; cycle < 2; ++cycle) {
    for (double target : {8.0, 3.0}) {
      const double sign = target > loop_.status().f_d ? 1.0 : -1.0;
      const double start = loop_.time();
      const double t_end = start + 10.0;
      // Press (or lift) with 3.5 N along the axis until within 0.1 N of the target.
      while (sign * (target - loop_.status().f_d) > 0.1 && loop_.time() < t_end) {
        push(0.001, [&](double) { return sign * 3.5 * minimumJerk(loop_.time() - start, 0.2) * frame.axis; }, Pedal::kHeld);
      }
      push(1.5, [](double) { return Eigen::Vector3d::Zero(); }, Pedal::kHeld,
           [&] { max_true_force = std::max(max_true_force, loop_.world_->tissueContact().normal_force); });
      if (sign > 0) reached_high = loop_.status().f_d; else reached_low = loop_.status().f_d;
      EXPECT_NEAR(loop_.status().f, loop_.status().f_d, 0.3) << "cycle " << cycle << " target " << target;
    }
  }
  const double held = loop_.status().f_d;
  push(2.0, [&](double) { return 3.5 * frame.axis; }, Pedal::kReleased);  // no change
  std::printf("pedal cycles to 8 N and 3 N: f_d %.2f / %.2f N, tissue force %.2f N max; pedal "
              "released: f_d %.2f → %.2f N, s moved %.2e\n", reached_high, reached_low,
              max_true_force, held, loop_.status().f_d, loop_.status().s - s);
  EXPECT_NEAR(reached_high, 8.0, 0.2);
  EXPECT_NEAR(reached_low, 3.0, 0.2);
  EXPECT_EQ(loop_.status().f_d, held);
  EXPECT_EQ(loop_.status().s, s);
}

TEST_F(InteractTest, TheCeilingHoldsHoweverHardTheOperatorPresses) {
  // The pedal held and the handle pressed ever harder, to 40 N (10 N/s): f_d stops at f_max, the
  // controller pulls back against the hand, and the tissue force stays below the 15 N ceiling.
  const PathFrame frame = frameHere();
  double max_true_force = 0.0, max_f_d = 0.0;
  push(6.0, [&](double t) { return std::min(40.0, 10.0 * t) * frame.axis; }, Pedal::kHeld, [&] {
    max_true_force = std::max(max_true_force, loop_.world_->tissueContact().normal_force);
    max_f_d = std::max(max_f_d, loop_.status().f_d);
  });
  std::printf("handle pressed to 40 N with the pedal held: f_d %.2f N max (f_max %.0f N), tissue force "
              "%.2f N max, mode %s, faults '%s'\n", max_f_d, fixture().f_max, max_true_force,
              examModeName(loop_.status().mode), faultNames(loop_.status().fault_flags).c_str());
  EXPECT_LE(max_f_d, fixture().f_max);
  EXPECT_LT(max_true_force, loop_.config_.safety.max_contact_force);
}

TEST_F(InteractTest, APedalThatFallsSilentCountsAsReleased) {
  const PathFrame frame = frameHere();
  loop_.loop_->notePedal(true, loop_.time());
  // Pressing with the pedal last heard now: f_d rises only for pedal_timeout.
  const double f_d = loop_.status().f_d;
  push(1.0, [&](double) { return 3.5 * frame.axis; }, Pedal::kSilent);
  const double timeout = loop_.config_.interact.pedal_timeout;
  const double rate = desiredForceRate(3.5, fixture());  // 4 N/s
  std::printf("pedal silent after one message, handle pressed with 3.5 N for 1 s: f_d %.2f → %.2f N "
              "(%.1f s of %.0f N/s allowed)\n", f_d, loop_.status().f_d, timeout, rate);
  EXPECT_FALSE(loop_.status().pedal_pressed);
  EXPECT_EQ(loop_.status().phase, ModePhase::kGuiding);
  EXPECT_LT(loop_.status().f_d - f_d, rate * timeout + 0.01);
  EXPECT_GT(loop_.status().f_d - f_d, 0.5 * rate * timeout);  // it did press while heard
}

TEST_F(InteractTest, ADetentLeavesTheProbeOnThePlannedSiteAndAPushGoesThroughIt) {
  // INTERACT commanded again while it holds the probe, now with a detent at a planned site 2 mm
  // further on: the fixture carries on where it is (no jolt, s unchanged at once), the idle
  // hand's probe moves onto the site, and a firm push along the path goes through the detent.
  const double length = loop_.path_.pathLength();
  const double s_here = loop_.status().s;
  const double site = s_here + 0.002 / length;
  ExamCommand interact;
  interact.mode = ExamMode::kInteract;
  interact.f_d = kForce;
  interact.s_start = site;
  interact.detent = true;
  loop_.resetWatch();
  loop_.command(interact);
  EXPECT_EQ(loop_.status().mode, ExamMode::kInteract);
  EXPECT_TRUE(loop_.status().motion_done);
  EXPECT_NEAR(loop_.status().s, s_here, 1e-5 / length);  // one tick of the detent at most
  push(2.0, [](double) { return Eigen::Vector3d::Zero(); }, Pedal::kReleased);
  const double placed = loop_.path_.closestPoint(loop_.world_->probePose().position).s;
  std::printf("detent 2 mm ahead: s %.4f → %.4f (site %.4f), the probe %.3f mm from the site, "
              "probe speed %.2f mm/s max\n", s_here, loop_.status().s, site,
              (placed - site) * length * 1e3, loop_.watch().max_probe_speed * 1e3);
  EXPECT_NEAR(loop_.status().s, site, 0.0001 / length);  // s on the site within 0.1 mm
  EXPECT_NEAR(placed, site, 0.0003 / length);           // the probe within 0.3 mm
  EXPECT_LT(loop_.watch().max_probe_speed, fixture().detent_speed + 0.003);
  const PathFrame frame = frameHere();
  push(1.0, [&](double t) { return 2.0 * minimumJerk(t, 0.3) * frame.tangent; }, Pedal::kReleased);
  EXPECT_GT((loop_.status().s - site) * length, fixture().detent_width);  // through it
  EXPECT_EQ(loop_.status().mode, ExamMode::kInteract);
}

}  // namespace
}  // namespace robdvt
