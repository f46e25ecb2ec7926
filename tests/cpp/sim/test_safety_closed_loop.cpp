// The safety findings of issue 9, each reproduced on the simulated world: the controller never
// drags the probe, never runs a joint into its limit, and stops safely (named fault) when a limit
// is reached. Numbers are printed for docs/safety.md.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <utility>

#include "closed_loop_harness.h"
#include "robdvt/loop/faults.h"

namespace robdvt {
namespace {

using testing::ClosedLoop;

// A copy of `plan`'s path moved rigidly by `offset` (m, B), planned from `q`.
PathPlan translated(const PathModel& path, const Eigen::Vector3d& offset, std::int64_t id,
                    KdlModel& model, const Vector7d& q) {
  PathModelData data = path.data();
  data.x0 += offset;
  data.xg += offset;
  data.id = id;
  auto plan = planPathReachability(model, PathModel(data), q, defaultControllerConfig().reachability);
  EXPECT_TRUE(std::holds_alternative<PathPlan>(plan)) << std::get<std::string>(plan);
  return std::get<PathPlan>(plan);
}

class SafetyTest : public ::testing::Test {
 protected:
  void SetUp() override {
    loop_.usePlannedPath("tests/data/oracle_path_default.json");
    loop_.tare();
  }

  void landAt(double s, double f_d) {
    loop_.command(ClosedLoop::land(f_d, s));
    ASSERT_LT(loop_.runUntilDone(30.0), 30.0) << "LAND did not settle";
  }

  const SafetyParams& limits() const { return loop_.config_.safety; }

  ClosedLoop loop_;
};

TEST_F(SafetyTest, SweepingBackAfterAHoldInContactMovesAlongThePathNotAcrossIt) {
  // Issue 9 finding 2: SWEEP to s = 0.6, HOLD, then SWEEP with s_start = 0 jumped the reference
  // back to path(0) and dragged the probe at 1.6 m/s in contact.
  landAt(0.0, 6.0);
  loop_.command(ClosedLoop::sweep(6.0, 0.015, 0.0, 0.6));
  ASSERT_LT(loop_.runUntilDone(40.0), 40.0);
  loop_.command(ClosedLoop::simple(ExamMode::kHold));
  loop_.run(0.5);
  loop_.resetWatch();
  double max_s_step = 0.0;
  double previous_s = loop_.status().s;
  loop_.command(ClosedLoop::sweep(6.0, 0.015, 0.0, 0.3));
  previous_s = loop_.status().s;  // where the probe was taken over (HOLD kept the sweep's end s)
  while (!loop_.status().motion_done && loop_.time() < 200.0) {
    loop_.tick();
    max_s_step = std::max(max_s_step, std::abs(loop_.status().s - previous_s));
    previous_s = loop_.status().s;
  }
  // v_s along s, which is arc length only to within kPathMaxSpeedRatio (path validation).
  const double speed_bound = 0.015 * kPathMaxSpeedRatio;
  std::printf("sweep back from HOLD in contact: probe speed max %.1f mm/s, force max %.2f N\n",
              loop_.watch().max_probe_speed * 1e3, loop_.watch().max_true_force);
  EXPECT_TRUE(loop_.status().motion_done);
  EXPECT_EQ(loop_.status().mode, ExamMode::kSweep);
  EXPECT_EQ(loop_.status().fault_flags, 0);
  EXPECT_NEAR(loop_.status().s, 0.3, 1e-9);
  EXPECT_LT(loop_.watch().max_probe_speed, speed_bound);
  EXPECT_LT(max_s_step * loop_.path_.pathLength(), 0.015 * 0.001 + 1e-9);  // m per tick
  EXPECT_LT(loop_.watch().max_true_force, 7.0);
}

TEST_F(SafetyTest, LandingFromBesideThePathGoesThroughFreeSpaceWithinTheMoveSpeedLimit) {
  // Finding 2: SWEEP or LAND from 10 cm beside the path moved the probe at 545 mm/s.
  const Pose beside = loop_.above(0.5, 0.01);
  const Eigen::Vector3d across = loop_.world_->phantom().axisDirection().cross(Eigen::Vector3d::UnitZ());
  loop_.command(ClosedLoop::move({beside.position + 0.1 * across, beside.orientation}));
  ASSERT_LT(loop_.runUntilDone(30.0), 30.0);
  for (const ExamMode mode : {ExamMode::kLand, ExamMode::kSweep}) {
    loop_.resetWatch();
    loop_.command(mode == ExamMode::kLand ? ClosedLoop::land(6.0, 0.5)
                                          : ClosedLoop::sweep(6.0, 0.015, 0.3, 0.35));
    ASSERT_LT(loop_.runUntilDone(60.0), 60.0) << examModeName(mode);
    std::printf("%s from 10 cm beside the path: probe speed max %.1f mm/s\n", examModeName(mode),
                loop_.watch().max_probe_speed * 1e3);
    EXPECT_EQ(loop_.status().fault_flags, 0);
    EXPECT_LT(loop_.watch().max_probe_speed, loop_.config_.move_limits.max_linear_speed);
    EXPECT_NEAR(loop_.status().f, 6.0, 0.3);
    // Then from there (in contact at s = 0.35 or 0.5) a LAND elsewhere lifts off first.
    loop_.command(ClosedLoop::simple(ExamMode::kRetract));
    ASSERT_LT(loop_.runUntilDone(30.0), 30.0);
    loop_.command(ClosedLoop::move({beside.position + 0.1 * across, beside.orientation}));
    ASSERT_LT(loop_.runUntilDone(30.0), 30.0);
  }
}

TEST_F(SafetyTest, LandingElsewhereWhilePressedLiftsOffAtTheScanSpeedFirst) {
  // Pressed on one path (moved 3 cm across the arm), then LAND on the oracle path: the probe
  // leaves the skin along its axis at ≤ the scan speed limit before it moves across.
  landAt(0.5, 6.0);
  const Eigen::Vector3d across = loop_.world_->phantom().axisDirection().cross(Eigen::Vector3d::UnitZ());
  const PathPlan oracle = loop_.loop_->plan();
  loop_.command(ClosedLoop::simple(ExamMode::kRetract));
  ASSERT_LT(loop_.runUntilDone(30.0), 30.0);
  loop_.usePlan(translated(loop_.path_, 0.03 * across, 2, *loop_.model_, loop_.robot_->state().q));
  landAt(0.5, 4.0);
  loop_.command(ClosedLoop::simple(ExamMode::kHold));  // holding, pressed: a new plan is taken
  loop_.usePlan(oracle);
  loop_.resetWatch();
  double max_speed_touching = 0.0;
  loop_.command(ClosedLoop::land(6.0, 0.5));
  EXPECT_EQ(loop_.status().phase, ModePhase::kLiftOff);
  while (!loop_.status().motion_done && loop_.time() < 300.0) {
    loop_.tick();
    if (loop_.world_->tissueContact().in_contact) {
      max_speed_touching = std::max(max_speed_touching, loop_.world_->probeTwist().head<3>().norm());
    }
  }
  std::printf("LAND elsewhere while pressed: speed in contact max %.1f mm/s, overall %.1f mm/s\n",
              max_speed_touching * 1e3, loop_.watch().max_probe_speed * 1e3);
  EXPECT_TRUE(loop_.status().motion_done);
  EXPECT_EQ(loop_.status().fault_flags, 0);
  EXPECT_LT(max_speed_touching, limits().max_contact_probe_speed);
  EXPECT_LT(loop_.watch().max_probe_speed, loop_.config_.move_limits.max_linear_speed);
}

TEST_F(SafetyTest, ReissuedLandInContactKeepsTheForceContinuous) {
  // A LAND re-issued while pressed carries on where the law is: over the second after it, neither
  // the F/T force nor the tissue's true force moves more than 0.3 N from where it was (its mean
  // over the 50 ms before), at any of the paper's forces.
  for (double f_d : {3.0, 6.0, 12.0}) {
    landAt(0.4, f_d);
    double measured_before = 0.0, true_before = 0.0;
    for (int k = 0; k < 50; ++k) {
      loop_.tick();
      measured_before += loop_.status().f / 50;
      true_before += loop_.robot_->simulationTruth().contact_force / 50;
    }
    double measured_jump = 0.0, true_jump = 0.0;
    loop_.command(ClosedLoop::land(f_d, 0.4));
    for (int k = 0; k < 1000; ++k) {
      loop_.tick();
      measured_jump = std::max(measured_jump, std::abs(loop_.status().f - measured_before));
      true_jump = std::max(true_jump, std::abs(loop_.robot_->simulationTruth().contact_force - true_before));
    }
    std::printf("re-issued LAND at %g N: force moved at most %.3f N (F/T), %.3f N (tissue)\n", f_d,
                measured_jump, true_jump);
    EXPECT_EQ(loop_.status().mode, ExamMode::kLand);
    EXPECT_EQ(loop_.status().fault_flags, 0);
    EXPECT_LT(measured_jump, 0.3) << f_d;
    EXPECT_LT(true_jump, 0.3) << f_d;
  }
}

TEST_F(SafetyTest, RetractFromTwelveNewtonsStaysWithinTheMoveSpeedLimit) {
  // Finding 4: RETRACT peaked at 110 mm/s against the 100 mm/s move limit.
  landAt(0.5, 12.0);
  loop_.resetWatch();
  const double start = loop_.time();
  loop_.command(ClosedLoop::simple(ExamMode::kRetract));
  const double unloaded = loop_.runUntil(
      [&] { return !loop_.world_->tissueContact().in_contact; }, 10.0);
  ASSERT_LT(loop_.runUntilDone(20.0), 20.0);
  std::printf("RETRACT from 12 N: off the skin after %.2f s, done after %.2f s, speed max %.1f mm/s\n",
              unloaded, loop_.time() - start, loop_.watch().max_probe_speed * 1e3);
  EXPECT_LT(loop_.watch().max_probe_speed, loop_.config_.move_limits.max_linear_speed);
  EXPECT_EQ(loop_.status().fault_flags, 0);
}

// A point on the table beside the arm (1 cm past where the skin meets it), across path point s.
Eigen::Vector3d besideTheArm(const ClosedLoop& loop, double s) {
  const Phantom& phantom = loop.world_->phantom();
  const Eigen::Vector3d across = phantom.axisDirection().cross(Eigen::Vector3d::UnitZ()).normalized();
  Eigen::Vector3d point = loop.path_.position(s);
  while (phantom.surfaceHeight(point.x(), point.y()) > phantom.tableHeight() + 1e-4) point += 1e-3 * across;
  point += 0.01 * across;
  point.z() = phantom.tableHeight();
  return point;
}

TEST_F(SafetyTest, AfterTheForceCeilingFiresTheForceNeverRisesFurther) {
  // Issue 20 finding 8: a MOVE into the table fired force_limit at 15.07 N, and the force then
  // reached 15.24 N during the RETRACT. Into the table beside the arm and into the arm itself.
  const Eigen::Quaterniond down = loop_.above(0.5, 0.01).orientation;
  const Eigen::Vector3d n_z = down * Eigen::Vector3d::UnitZ();
  for (const Eigen::Vector3d& surface :
       {besideTheArm(loop_, 0.5), Eigen::Vector3d(loop_.path_.position(0.3))}) {
    for (const double above : {0.05, 0.02}) {  // over the surface, then 2 cm above it
      loop_.command(ClosedLoop::move({surface - above * n_z, down}));
      ASSERT_LT(loop_.runUntilDone(30.0), 30.0);
      ASSERT_EQ(loop_.status().fault_flags, 0) << "the MOVE to " << above << " m above did not arrive";
    }
    loop_.command(ClosedLoop::move({surface + 0.03 * n_z, down}));
    double fired_at = -1.0;      // N, the F/T force norm in the tick the ceiling fired
    double true_at_fire = 0.0;   // N, the tissue's force then (ground truth)
    double measured_after = 0.0;
    double true_after = 0.0;
    for (int k = 0; k < 8000 && !(loop_.status().mode == ExamMode::kRetract && loop_.status().motion_done); ++k) {
      loop_.tick();
      const double measured = loop_.status().f;
      const double truth = loop_.world_->tissueContact().normal_force;
      if (fired_at < 0.0 && (loop_.status().fault_flags & kFaultForceLimit)) {
        fired_at = measured;
        true_at_fire = truth;
      } else if (fired_at >= 0.0) {
        measured_after = std::max(measured_after, measured);
        true_after = std::max(true_after, truth);
      }
    }
    std::printf("force ceiling: fired at %.2f N (tissue %.2f N); after it at most %.2f N (tissue %.2f N)\n",
                fired_at, true_at_fire, measured_after, true_after);
    ASSERT_GE(fired_at, 0.0) << "the force ceiling never fired";
    EXPECT_EQ(loop_.status().mode, ExamMode::kRetract);
    EXPECT_TRUE(loop_.status().motion_done);
    EXPECT_LE(measured_after, fired_at);
    // The tissue's own force leads the F/T reading (its 100 Hz low-pass) and the commanded
    // torque may change by at most tau_rate_max per tick: it may go on rising for a tick or two,
    // by less than the F/T's noise (0.02 N, 1σ per tick). Before: 0.16 and 0.55 N.
    EXPECT_LE(true_after, true_at_fire + 0.02);
    EXPECT_FALSE(loop_.world_->tissueContact().in_contact);
    loop_.command(ClosedLoop::simple(ExamMode::kHold));
  }
}

TEST(SafetySpeedFault, AProbeSpeedFaultBrakesWithoutOvershoot) {
  // The free-space speed limit set below the MOVE's own speed: the fault fires while the probe
  // still accelerates, and the FAULT hold must stop it without going faster.
  ControllerConfig config = defaultControllerConfig();
  config.safety.max_free_probe_speed = 0.05;
  ClosedLoop loop("models/phantoms/default.yaml", config);
  loop.usePlannedPath("tests/data/oracle_path_default.json");
  loop.command(ClosedLoop::move(loop.above(0.0, 0.05)));
  loop.command(ClosedLoop::move(loop.above(1.0, 0.05)));
  double at_fault = -1.0;
  double after = 0.0;
  double fault_time = 0.0;
  while (loop.time() < 30.0 && !(at_fault >= 0.0 && loop.time() - fault_time > 1.0)) {
    loop.tick();
    const double speed = loop.world_->probeTwist().head<3>().norm();
    if (at_fault < 0.0 && (loop.status().fault_flags & kFaultProbeSpeed)) {
      at_fault = speed;
      fault_time = loop.time();
    } else if (at_fault >= 0.0) {
      after = std::max(after, speed);
    }
  }
  std::printf("probe speed fault at %.1f mm/s: at most %.1f mm/s after it, %.1f mm/s 1 s later\n",
              at_fault * 1e3, after * 1e3, loop.world_->probeTwist().head<3>().norm() * 1e3);
  ASSERT_GE(at_fault, 0.0) << "the speed limit never fired";
  EXPECT_EQ(loop.status().mode, ExamMode::kFault);
  EXPECT_LE(after, at_fault);
  EXPECT_LT(loop.world_->probeTwist().head<3>().norm(), 1e-3);
}

TEST_F(SafetyTest, AnUnreachableMoveIsNeverDoneAndFaultsNotArrived) {
  // Finding 4: MOVE reported done when its reference ended, not when the probe arrived.
  // Probe pointing down 1 m in front of the base (the bridge's coarse reach check would refuse
  // it; the state machine must not rely on that).
  const Pose out_of_reach{Eigen::Vector3d(1.0, 0.0, 0.1), loop_.above(0.5, 0.05).orientation};
  loop_.command(ClosedLoop::move(out_of_reach));
  bool ever_done = false;
  while (loop_.status().mode == ExamMode::kMove && loop_.time() < 60.0) {
    ever_done = ever_done || loop_.status().motion_done;
    loop_.tick();
  }
  std::printf("out-of-reach MOVE: stopped in %s with %s\n", examModeName(loop_.status().mode),
              faultNames(loop_.status().fault_flags).c_str());
  EXPECT_FALSE(ever_done);
  EXPECT_EQ(loop_.status().mode, ExamMode::kFault);
  EXPECT_TRUE(loop_.status().fault_flags & (kFaultNotArrived | kFaultJointLimit));
}

TEST_F(SafetyTest, LandingOnAPathInTheAirStopsAfterItsTravelBound) {
  // Finding 4: LAND had no time or travel limit.
  loop_.command(ClosedLoop::simple(ExamMode::kHold));
  loop_.usePlan(translated(loop_.path_, Eigen::Vector3d(0.0, 0.0, 0.1), 3, *loop_.model_,
                           loop_.robot_->state().q));
  loop_.command(ClosedLoop::land(6.0, 0.5));
  double descent_start = -1.0;
  loop_.runUntil([&] {
    if (descent_start < 0.0 && loop_.status().phase == ModePhase::kLanding) {
      descent_start = loop_.robot_->state().time;
    }
    return loop_.status().mode != ExamMode::kLand;
  }, 60.0);
  const double descended = (loop_.time() - descent_start) * loop_.config_.approach_speed;
  std::printf("LAND in the air: stopped after %.1f mm of descent with %s\n", descended * 1e3,
              faultNames(loop_.status().fault_flags).c_str());
  EXPECT_EQ(loop_.status().mode, ExamMode::kRetract);
  EXPECT_TRUE(loop_.status().fault_flags & kFaultNoContact);
  EXPECT_NEAR(descended, limits().land_max_travel, 0.002);
}

TEST_F(SafetyTest, PushingTheProbeOffItsPathInContactRetractsInTheSameTick) {
  landAt(0.3, 6.0);
  loop_.command(ClosedLoop::sweep(6.0, 0.01, 0.3, 0.6));
  loop_.run(1.0);
  // A hand pushing across the arm ever harder (10 N/s on the handle), slowly enough that the
  // tracking bound, not the contact speed limit, is what trips.
  const Eigen::Vector3d across = loop_.world_->phantom().axisDirection().cross(Eigen::Vector3d::UnitZ());
  const double start = loop_.time();
  double error_before = 0.0;
  while (loop_.status().mode == ExamMode::kSweep && loop_.time() < start + 10.0) {
    Vector6d push = Vector6d::Zero();
    push.head<3>() = 10.0 * (loop_.time() - start) * across;
    loop_.world_->setHandWrench(push);
    const Eigen::Vector3d e = loop_.status().pose_error.head<3>();
    const Eigen::Vector3d n = loop_.world_->probePose().orientation * Eigen::Vector3d::UnitZ();
    error_before = (e - n * n.dot(e)).norm();
    loop_.tick();
  }
  loop_.world_->setHandWrench(Vector6d::Zero());
  std::printf("push across: RETRACT with %s after %.2f s, %.2f mm off the reference the tick before\n",
              faultNames(loop_.status().fault_flags).c_str(), loop_.time() - start,
              error_before * 1e3);
  EXPECT_EQ(loop_.status().mode, ExamMode::kRetract);
  EXPECT_TRUE(loop_.status().fault_flags & kFaultTracking);
  EXPECT_LT(error_before, limits().tracking_position);  // the reaction is the crossing tick
  EXPECT_GT(error_before, limits().tracking_position - 0.0005);
  loop_.runUntilDone(10.0);
  EXPECT_FALSE(loop_.world_->tissueContact().in_contact);
}

// Sweeps the wrist-limit phantom's path as fitted, without the reachability plan (as the old
// controller did); returns the status where the sweep stopped and the joint-limit distance of
// the tick before.
std::pair<ControllerStatus, double> sweepAsFitted(const ControllerConfig& config) {
  ClosedLoop loop("models/phantoms/wrist-limit.yaml", config);
  loop.useUnplannedPath("tests/data/oracle_path_wrist_limit.json");
  loop.tare();
  loop.command(ClosedLoop::land(6.0, 0.0));
  loop.runUntilDone(30.0);
  loop.command(ClosedLoop::sweep(6.0, 0.015, 0.0, 1.0));
  double distance_before = 1e9;
  while (loop.status().mode == ExamMode::kSweep && loop.time() < 200.0) {
    distance_before = loop.status().joint_limit_distance;
    loop.tick();
  }
  std::printf("as-fitted wrist-limit path: stopped in %s at s = %.3f with %s (joint distance "
              "%.3f rad)\n", examModeName(loop.status().mode), loop.status().s,
              faultNames(loop.status().fault_flags).c_str(), loop.status().joint_limit_distance);
  return {loop.status(), distance_before};
}

TEST(SafetyWristLimit, TheAsFittedPathIsStoppedByAReflexNotFollowedIntoTheLimit) {
  // Finding 3: an arm placed where the as-fitted path drives joint 7 into its limit finished
  // with exit 0, 18 mm off the path. Without the plan, the tracking reflex stops it first.
  const auto [status, distance_before] = sweepAsFitted(defaultControllerConfig());
  EXPECT_EQ(status.mode, ExamMode::kRetract);
  EXPECT_TRUE(status.fault_flags & kFaultTracking);
}

TEST(SafetyWristLimit, TheJointLimitReflexRetractsInTheTickAJointEntersItsMargin) {
  ControllerConfig loose_tracking = defaultControllerConfig();
  loose_tracking.safety.tracking_position = 0.1;      // so that the joint limit is what trips
  loose_tracking.safety.tracking_orientation = 1.0;
  loose_tracking.safety.max_contact_probe_speed = 0.2;
  const auto [status, distance_before] = sweepAsFitted(loose_tracking);
  EXPECT_EQ(status.mode, ExamMode::kRetract);
  EXPECT_TRUE(status.fault_flags & kFaultJointLimit);
  EXPECT_GE(distance_before, loose_tracking.safety.joint_limit_margin);
  EXPECT_LT(status.joint_limit_distance, loose_tracking.safety.joint_limit_margin);
}

TEST(SafetyWristLimit, ALandFarAlongThePathAfterASweepStaysUnderTheFreeSpaceSpeedLimit) {
  // Issue 20 finding 9: after SWEEP → RETRACT → HOLD → TARE, a LAND far along the path: its
  // transit pulled the posture across the shoulder singularity (the plan's posture at s = 0.5
  // has joints 5 and 7 2.3 and 2.7 rad from the probe's), whipping joints 1 and 3, and the probe
  // tripped probe_speed at 125 mm/s and peaked at 170 mm/s. The posture now changes within a
  // quarter of each joint's velocity limit, in a critically damped null space.
  ClosedLoop loop("models/phantoms/wrist-limit.yaml");
  loop.usePlannedPath("tests/data/oracle_path_wrist_limit.json");
  loop.tare();
  loop.command(ClosedLoop::land(6.0, 0.0));
  ASSERT_LT(loop.runUntilDone(30.0), 30.0);
  loop.command(ClosedLoop::sweep(6.0, 0.03, 0.0, 1.0));
  ASSERT_LT(loop.runUntilDone(60.0), 60.0);
  loop.command(ClosedLoop::simple(ExamMode::kRetract));
  ASSERT_LT(loop.runUntilDone(30.0), 30.0);
  loop.command(ClosedLoop::simple(ExamMode::kHold));
  loop.run(0.2);
  loop.tare();
  const double distance = (loop.above(0.5, 0.0).position - loop.world_->probePose().position).norm();
  loop.resetWatch();
  loop.command(ClosedLoop::land(6.0, 0.5));
  loop.runUntilDone(60.0);
  std::printf("LAND %.0f mm from the probe after a sweep: probe speed max %.1f mm/s, %s\n",
              distance * 1e3, loop.watch().max_probe_speed * 1e3,
              faultNames(loop.status().fault_flags).c_str());
  EXPECT_GT(distance, 0.15);
  EXPECT_EQ(loop.status().fault_flags, 0);
  EXPECT_EQ(loop.status().mode, ExamMode::kLand);
  EXPECT_TRUE(loop.status().motion_done);
  EXPECT_LT(loop.watch().max_probe_speed, loop.config_.move_limits.max_linear_speed);
}

TEST(SafetyWristLimit, ThePlannedPathIsSweptWithTheProbeTurnedAndWithinTheForceBound) {
  ClosedLoop loop("models/phantoms/wrist-limit.yaml");
  loop.usePlannedPath("tests/data/oracle_path_wrist_limit.json");
  loop.tare();
  EXPECT_TRUE(loop.loop_->plan().flipped);
  loop.command(ClosedLoop::land(6.0, 0.0));
  ASSERT_LT(loop.runUntilDone(60.0), 60.0);
  loop.command(ClosedLoop::sweep(6.0, 0.015, 0.0, 1.0));
  loop.resetWatch();
  double max_error = 0.0;
  double max_off_path = 0.0;
  while (!loop.status().motion_done && loop.time() < 300.0 && loop.status().mode == ExamMode::kSweep) {
    loop.tick();
    max_error = std::max(max_error, std::abs(loop.status().e_f));
    const Eigen::Vector3d p = loop.world_->probePose().position;
    const PathClosestPoint closest = loop.path_.closestPoint(p, loop.status().s, 0.05);
    const Eigen::Vector3d n = loop.path_.orientation(closest.s) * Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d off = p - closest.position;
    max_off_path = std::max(max_off_path, (off - n * n.dot(off)).norm());
  }
  std::printf("planned wrist-limit path (turned 180°, slowest %.1f mm/s): |e_f| max %.2f N, off "
              "path max %.2f mm, joint distance min %.3f rad\n",
              loop.loop_->plan().min_speed_limit * 1e3, max_error, max_off_path * 1e3,
              loop.watch().min_joint_limit_distance);
  EXPECT_TRUE(loop.status().motion_done);
  EXPECT_EQ(loop.status().fault_flags, 0);
  EXPECT_LT(max_error, 0.6);
  EXPECT_GT(loop.watch().min_joint_limit_distance, loop.config_.safety.joint_limit_margin);
  // 4 mm bumps of 15 mm width on a 2400 N/m arm push the probe across by up to ~1.8 mm
  // (the 1200 N/m lateral impedance): the paper's 1 mm is not met on this phantom.
  EXPECT_LT(max_off_path, 2.5e-3);
}

}  // namespace
}  // namespace robdvt
