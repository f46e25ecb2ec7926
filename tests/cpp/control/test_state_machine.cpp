// The exam state machine on a scripted robot, linked against robdvt_control alone: no MuJoCo, no
// LCM (the layering of docs/design.md: a libfranka backend would link this library alone). The robot's
// state is set by the test — a probe pose (through IK) and the force it presses with — so each
// transition and safety reaction is checked on exactly the state that should cause it.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <variant>

#include "allocation_counter.h"
#include "robdvt/control/payload_compensation.h"
#include "robdvt/loop/control_loop.h"
#include "robdvt/loop/faults.h"
#include "robdvt/path/path_model_json.h"
#include "robdvt/robot/inverse_kinematics.h"
#include "robdvt/robot/panda_limits.h"

namespace robdvt {
namespace {

const std::string kUrdf = "models/panda/panda.urdf";

// A RobotInterface whose state the test writes: step() only advances time.
class ScriptedRobot final : public RobotInterface {
 public:
  explicit ScriptedRobot(const Payload& payload) : model_(kUrdf), payload_(payload) {
    state_.q = toVector7d(kPandaReadyPose);
    press(0.0);
  }
  const RobotState& state() const override { return state_; }
  double period() const override { return 0.001; }
  void step(const Vector7d&) override { state_.time += period(); }

  // Puts the probe at `pose` (IK from the current configuration), at rest.
  void place(const Pose& pose) {
    const IkResult ik = solveInverseKinematics(model_, pose, state_.q, pandaJointRange(), IkParams{});
    ASSERT_TRUE(ik.converged);
    state_.q = ik.q;
    state_.dq.setZero();
    press(force_);
  }
  // The F/T reading of a probe pressing with `force` N along +z_P (plus `lateral` N along x_P).
  void press(double force, double lateral = 0.0) {
    force_ = force;
    Eigen::Isometry3d T_B_P;
    model_.pose(state_.q, T_B_P);
    Vector6d wanted = Vector6d::Zero();
    wanted[0] = lateral;
    wanted[2] = force;
    // environmentWrench is the reading plus the payload's weight: invert it.
    state_.ft_wrench_S = wanted - environmentWrench(Vector6d::Zero(), T_B_P.linear(), payload_);
  }
  // A hand on the handle pushing with `hand` (N, B): the joint-torque estimate sees it besides
  // the tissue's reaction to the pressing probe, the F/T sensor does not.
  void handPush(const Eigen::Vector3d& hand) {
    Eigen::Isometry3d T_B_P;
    model_.pose(state_.q, T_B_P);
    const Vector6d environment = environmentWrench(state_.ft_wrench_S, T_B_P.linear(), payload_);
    state_.O_F_ext_hat_K.setZero();
    state_.O_F_ext_hat_K.head<3>() = hand - T_B_P.linear() * environment.head<3>();
  }
  RobotState& mutableState() { return state_; }

 private:
  KdlModel model_;
  Payload payload_;
  RobotState state_;
  double force_ = 0.0;
};

class StateMachineTest : public ::testing::Test {
 protected:
  StateMachineTest() : robot_(config_.payload), model_(kUrdf) {}

  void SetUp() override {
    loop_ = std::make_unique<ControlLoop>(robot_, model_, config_);
    path_ = PathModel(loadPathModelJson("tests/data/oracle_path_default.json"));
    pushPlan(path_);
    tick();
    ASSERT_EQ(loop_->path().id(), path_.id());
  }

  void pushPlan(const PathModel& path) {
    auto plan = planPathReachability(model_, path, robot_.state().q, config_.reachability);
    ASSERT_TRUE(std::holds_alternative<PathPlan>(plan)) << std::get<std::string>(plan);
    ASSERT_TRUE(loop_->pathInbox().tryPush(std::get<PathPlan>(plan)));
  }
  void tick() {
    loop_->noteCommander(true, robot_.state().time);
    loop_->tick();
  }
  void command(ExamCommand c) {
    c.command_id = ++id_;
    ASSERT_TRUE(loop_->inbox().tryPush(c));
    tick();
  }
  // The probe pressed `depth` into the skin at path point s with `force`.
  void pressAt(double s, double depth, double force) {
    const Eigen::Quaterniond q = loop_->plan().orientation(s);
    robot_.place({path_.position(s) + depth * (q * Eigen::Vector3d::UnitZ()), q});
    robot_.press(force);
  }
  // The probe follows the controller's reference exactly (the reference's z_f includes the
  // spring deflection that presses: stay `depth` below the path point instead).
  void followReference(double depth, double force) { pressAt(loop_->status().s, depth, force); }

  // The controller's path-offset clear count, which a path offset must carry.
  std::int64_t clears() const { return loop_->status().path_offset_clears; }

  static ExamCommand of(ExamMode mode, double f_d = 6.0, double s_start = 0.0, double s_end = 1.0) {
    ExamCommand c;
    c.mode = mode;
    c.f_d = f_d;
    c.v_s = 0.015;
    c.s_start = s_start;
    c.s_end = s_end;
    return c;
  }

  ControllerConfig config_ = defaultControllerConfig();
  ScriptedRobot robot_;
  KdlModel model_;
  std::unique_ptr<ControlLoop> loop_;
  PathModel path_;
  std::int64_t id_ = 0;
};

TEST_F(StateMachineTest, StartsInHoldAndLeavesAFaultOnlyForHold) {
  EXPECT_EQ(loop_->status().mode, ExamMode::kHold);
  EXPECT_TRUE(loop_->status().motion_done);
  ExamCommand move = of(ExamMode::kMove);
  move.target = {path_.position(0.5) + 0.05 * Eigen::Vector3d::UnitZ(), path_.orientation(0.5)};
  command(move);
  EXPECT_EQ(loop_->status().mode, ExamMode::kMove);
  EXPECT_EQ(loop_->status().phase, ModePhase::kTransit);
  EXPECT_FALSE(loop_->status().motion_done);
  robot_.mutableState().dq[3] = std::numeric_limits<double>::quiet_NaN();
  tick();
  EXPECT_EQ(loop_->status().mode, ExamMode::kFault);
  EXPECT_TRUE(loop_->status().fault_flags & kFaultNonFiniteState);
  EXPECT_FALSE(loop_->status().motion_done);  // a fault is never a finished motion
  robot_.mutableState().dq.setZero();
  command(of(ExamMode::kSweep));
  EXPECT_EQ(loop_->status().mode, ExamMode::kFault);  // ignored
  EXPECT_NE(loop_->status().last_command_id, id_);
  command(of(ExamMode::kHold));
  EXPECT_EQ(loop_->status().mode, ExamMode::kHold);
  EXPECT_EQ(loop_->status().fault_flags, 0);
}

// The joint-torque estimate of a moving arm carries its joints' friction (up to ~2 N as a
// RETRACT ends, measured), and at rest single ticks of its noise pass f_low: a TARE judges
// contact once it has held the arm for settle_time, from the estimate low-passed.
TEST_F(StateMachineTest, ATareJudgesContactOnceTheArmIsHeldStill) {
  const double f_low = config_.contact_filter.f_low;
  RobotState& state = robot_.mutableState();
  // Moving with friction reading 1.5 f_low: taken; the hold stops the arm, the "force" goes.
  state.dq[3] = 0.05;
  state.O_F_ext_hat_K[2] = 1.5 * f_low;
  for (int k = 0; k < 300; ++k) tick();
  command(of(ExamMode::kTare));
  EXPECT_EQ(loop_->status().mode, ExamMode::kTare);
  for (int k = 0; k < 20; ++k) tick();
  state.dq.setZero();
  state.O_F_ext_hat_K.setZero();
  // Single noise ticks of 1.5 f_low, one every 50 ms while averaging: still no contact.
  for (int k = 0; !loop_->status().motion_done && loop_->status().mode == ExamMode::kTare &&
                  k < 2000;
       ++k) {
    state.O_F_ext_hat_K[2] = k % 50 == 0 ? 1.5 * f_low : 0.0;
    tick();
  }
  EXPECT_EQ(loop_->status().mode, ExamMode::kTare);
  EXPECT_TRUE(loop_->status().motion_done);
  EXPECT_EQ(loop_->status().fault_flags, 0);
  // Pressed with 1.5 f_low that stays once the hold has had settle_time: a contact, found then.
  state.O_F_ext_hat_K[2] = 1.5 * f_low;
  for (int k = 0; k < 300; ++k) tick();
  command(of(ExamMode::kTare));
  EXPECT_EQ(loop_->status().mode, ExamMode::kTare);
  const double entered = robot_.state().time;
  while (loop_->status().mode == ExamMode::kTare && robot_.state().time < entered + 1.0) tick();
  EXPECT_EQ(loop_->status().mode, ExamMode::kFault);
  EXPECT_TRUE(loop_->status().fault_flags & kFaultTareInContact);
  EXPECT_NEAR(robot_.state().time - entered, config_.tare.settle_time, 0.0015);
}

TEST_F(StateMachineTest, ReissuedLandInContactKeepsPressingWithoutTheApproachPush) {
  // Today's code reset α and pushed at v_0 for ~50 ms: here α starts at its steady state.
  pressAt(0.4, 0.004, 6.0);
  command(of(ExamMode::kLand, 6.0, 0.4));
  EXPECT_EQ(loop_->status().phase, ModePhase::kInContact);
  double max_v_f = 0.0;
  for (int k = 0; k < 100; ++k) {
    tick();
    max_v_f = std::max(max_v_f, std::abs(loop_->status().v_f));
  }
  EXPECT_NEAR(loop_->status().alpha, 1.0, 1e-9);
  EXPECT_LT(max_v_f, 1e-6);  // e_f = 0: the force law asks for nothing
  command(of(ExamMode::kLand, 6.0, 0.4));  // and again
  EXPECT_EQ(loop_->status().phase, ModePhase::kInContact);
  EXPECT_NEAR(loop_->status().alpha, 1.0, 1e-9);
}

TEST_F(StateMachineTest, SweepsBackwardsFromWhereTheProbeIs) {
  pressAt(0.6, 0.004, 6.0);
  command(of(ExamMode::kLand, 6.0, 0.6));
  command(of(ExamMode::kSweep, 6.0, 0.6, 0.5));
  double previous = loop_->status().s;
  const double max_step = 0.015 / path_.pathLength() * 0.001 * (1.0 + 1e-9);
  while (!loop_->status().motion_done && robot_.state().time < 30.0) {
    tick();
    followReference(0.004, 6.0);
    const double s = loop_->status().s;
    ASSERT_LE(s, previous + 1e-12);
    ASSERT_LE(previous - s, max_step);
    previous = s;
  }
  EXPECT_TRUE(loop_->status().motion_done);
  EXPECT_EQ(loop_->status().s, 0.5);
  EXPECT_EQ(loop_->status().fault_flags, 0);
}

TEST_F(StateMachineTest, APathArrivingDuringAContactModeWaitsUntilItEnds) {
  pressAt(0.3, 0.004, 6.0);
  command(of(ExamMode::kLand, 6.0, 0.3));
  PathModelData data = path_.data();
  data.id = path_.id() + 1;
  pushPlan(PathModel(data));
  for (int k = 0; k < 50; ++k) tick();
  EXPECT_EQ(loop_->path().id(), path_.id());  // deferred
  command(of(ExamMode::kHold));
  tick();  // taken at the start of the first tick out of the contact mode
  EXPECT_EQ(loop_->path().id(), data.id);
}

TEST_F(StateMachineTest, LeavingTheWorkspaceInContactFaults) {
  pressAt(0.2, 0.004, 6.0);
  command(of(ExamMode::kLand, 6.0, 0.2));
  ASSERT_EQ(loop_->status().phase, ModePhase::kInContact);
  Pose outside{Eigen::Vector3d(0.28, 0.0, 0.1), loop_->plan().orientation(0.2)};  // x < 0.30
  robot_.place(outside);
  tick();
  EXPECT_EQ(loop_->status().mode, ExamMode::kFault);
  EXPECT_TRUE(loop_->status().fault_flags & kFaultWorkspace);
}

TEST_F(StateMachineTest, AJointFasterThanItsLimitFaultsInFreeSpace) {
  robot_.mutableState().dq[5] = 1.01 * kPandaDqMax[5];
  tick();
  EXPECT_EQ(loop_->status().mode, ExamMode::kFault);
  EXPECT_TRUE(loop_->status().fault_flags & kFaultJointVelocity);
}

TEST_F(StateMachineTest, AForceAboveTheCeilingInAnyDirectionRetractsEvenFromAFault) {
  robot_.mutableState().dq[0] = std::numeric_limits<double>::quiet_NaN();
  tick();
  robot_.mutableState().dq[0] = 0.0;
  ASSERT_EQ(loop_->status().mode, ExamMode::kFault);
  robot_.press(2.0, 15.5);  // mostly sideways: |f| = 15.6 N, along z_P only 2 N
  tick();
  EXPECT_EQ(loop_->status().mode, ExamMode::kRetract);
  EXPECT_TRUE(loop_->status().fault_flags & kFaultForceLimit);
  tick();
  EXPECT_EQ(loop_->status().mode, ExamMode::kRetract);  // and keeps retracting
}

TEST_F(StateMachineTest, ASilentCommanderRetractsAContactModeAfterItsTimeoutOfRobotTime) {
  pressAt(0.5, 0.004, 6.0);
  command(of(ExamMode::kLand, 6.0, 0.5));
  const double silent_since = robot_.state().time;
  while (loop_->status().mode == ExamMode::kLand && robot_.state().time < silent_since + 2.0) {
    loop_->tick();  // no heartbeat
  }
  EXPECT_EQ(loop_->status().mode, ExamMode::kRetract);
  EXPECT_TRUE(loop_->status().fault_flags & kFaultWatchdog);
  EXPECT_NEAR(robot_.state().time - silent_since, config_.safety.commander_timeout, 0.0025);
}

// A commander that fell silent and goes on sending from stale state (a SIGSTOPped workflow
// raising the force of a compression ramp) must not land the probe again unseen: the watchdog's
// reaction stands, flags and all, until a HOLD acknowledges it.
TEST_F(StateMachineTest, AFaultReactionStandsUntilAHoldAcknowledgesIt) {
  pressAt(0.5, 0.004, 6.0);
  command(of(ExamMode::kSweep, 6.0, 0.5, 0.5));
  while (loop_->status().mode == ExamMode::kSweep) loop_->tick();  // silent past the timeout
  ASSERT_EQ(loop_->status().mode, ExamMode::kRetract);
  command(of(ExamMode::kSweep, 7.0, 0.5, 0.5));  // the stale ramp's next step
  EXPECT_EQ(loop_->status().mode, ExamMode::kRetract);
  EXPECT_TRUE(loop_->status().fault_flags & kFaultWatchdog);
  EXPECT_NE(loop_->status().last_command_id, id_);
  command(of(ExamMode::kRetract));  // a RETRACT is taken and keeps the flags
  EXPECT_EQ(loop_->status().mode, ExamMode::kRetract);
  EXPECT_EQ(loop_->status().last_command_id, id_);
  EXPECT_TRUE(loop_->status().fault_flags & kFaultWatchdog);
  command(of(ExamMode::kHold));
  EXPECT_EQ(loop_->status().fault_flags, 0);
  command(of(ExamMode::kSweep, 6.0, 0.5, 0.5));
  EXPECT_EQ(loop_->status().mode, ExamMode::kSweep);
  EXPECT_EQ(loop_->status().last_command_id, id_);
}

ExamCommand interactAt(double s_start, double f_d) {
  ExamCommand c;
  c.mode = ExamMode::kInteract;
  c.f_d = f_d;
  c.s_start = s_start;
  return c;
}

TEST_F(StateMachineTest, InteractWithoutAPathIsRefusedAndFlagged) {
  ControlLoop bare(robot_, model_, config_);
  ExamCommand c = interactAt(0.3, 4.0);
  c.command_id = 1;
  ASSERT_TRUE(bare.inbox().tryPush(c));
  bare.tick();
  EXPECT_EQ(bare.status().mode, ExamMode::kHold);
  EXPECT_TRUE(bare.status().fault_flags & kFaultNoPath);
}

TEST_F(StateMachineTest, InteractInContactNearThePathTakesTheProbeOverWhereItIs) {
  pressAt(0.4, 0.004, 6.0);
  command(interactAt(0.1, 4.0));
  EXPECT_EQ(loop_->status().mode, ExamMode::kInteract);
  EXPECT_EQ(loop_->status().phase, ModePhase::kGuiding);
  EXPECT_NEAR(loop_->status().s, 0.4, 1e-3);  // where the probe is, not s_start
  tick();
  EXPECT_TRUE(loop_->status().motion_done);
  // f_d ramps from the force it presses with (two ticks at 5 N/s) ...
  EXPECT_NEAR(loop_->status().f_d, 6.0 - 2 * config_.approach.max_force_rate * 0.001, 1e-9);
  for (int k = 0; k < 1000; ++k) tick();
  EXPECT_NEAR(loop_->status().f_d, 4.0, 1e-9);  // ... to the command's at max_force_rate
}

TEST_F(StateMachineTest, InteractFromFreeSpaceApproachesAndLandsFirst) {
  command(interactAt(0.3, 4.0));
  EXPECT_EQ(loop_->status().mode, ExamMode::kInteract);
  EXPECT_EQ(loop_->status().phase, ModePhase::kTransit);
  EXPECT_FALSE(loop_->status().motion_done);
  EXPECT_EQ(loop_->status().s, 0.3);
}

TEST_F(StateMachineTest, TheHandMovesSAlongThePathAndWithThePedalChangesTheForce) {
  pressAt(0.4, 0.004, 4.0);
  command(interactAt(0.4, 4.0));
  const double path_length = path_.pathLength();
  const auto tangent = [&] { return loop_->plan().sample(loop_->status().s).position_ds.normalized(); };
  // 2 N along the path: beyond the 1.29 N that reaches the 20 mm/s cap once the 5 Hz filter is in.
  for (int k = 0; k < 300; ++k) {
    robot_.handPush(2.0 * tangent());
    tick();
    followReference(0.004, 4.0);
  }
  EXPECT_EQ(loop_->status().phase, ModePhase::kGuiding);
  double s = loop_->status().s;
  robot_.handPush(2.0 * tangent());
  tick();
  EXPECT_NEAR((loop_->status().s - s) * path_length / 0.001, config_.interact.fixture.max_path_speed, 1e-9);
  EXPECT_NEAR(loop_->status().interaction_force.norm(), 2.0, 0.01);
  // The pedal held: s stops (within the 0.1 m/s² of the fixture: 0.2 s from 20 mm/s); the same
  // push along the path changes no force.
  const Eigen::Vector3d axis = loop_->kinematics().pose.orientation * Eigen::Vector3d::UnitZ();
  for (int k = 0; k < 200; ++k) {
    loop_->notePedal(true, robot_.state().time);
    robot_.handPush(2.0 * tangent());
    tick();
  }
  EXPECT_EQ(loop_->status().phase, ModePhase::kPressing);
  s = loop_->status().s;
  const double f_d = loop_->status().f_d;
  for (int k = 0; k < 100; ++k) {
    loop_->notePedal(true, robot_.state().time);
    robot_.handPush(2.0 * tangent());
    tick();
  }
  EXPECT_EQ(loop_->status().s, s);
  EXPECT_EQ(loop_->status().f_d, f_d);
  // Pressing the handle into the skin with 3.5 N: f_d rises at 2·(3.5 − 1.5) = 4 N/s.
  for (int k = 0; k < 300; ++k) {
    loop_->notePedal(true, robot_.state().time);
    robot_.handPush(3.5 * axis);
    tick();
  }
  const double before = loop_->status().f_d;
  loop_->notePedal(true, robot_.state().time);
  tick();
  EXPECT_NEAR((loop_->status().f_d - before) / 0.001, 4.0, 0.01);
}

TEST_F(StateMachineTest, APedalSilentForItsTimeoutIsReleased) {
  pressAt(0.4, 0.004, 4.0);
  command(interactAt(0.4, 4.0));
  loop_->notePedal(true, robot_.state().time);
  const double heard = robot_.state().time;
  while (robot_.state().time - heard < config_.interact.pedal_timeout - 0.0005) {
    tick();
    ASSERT_TRUE(loop_->status().pedal_pressed);
    ASSERT_EQ(loop_->status().phase, ModePhase::kPressing);
  }
  tick();
  tick();
  EXPECT_FALSE(loop_->status().pedal_pressed);
  EXPECT_EQ(loop_->status().phase, ModePhase::kGuiding);
  loop_->notePedal(false, robot_.state().time);  // a released pedal is released at once
  tick();
  EXPECT_FALSE(loop_->status().pedal_pressed);
}

// The probe `depth` into the skin at path point s, shifted by the controller's path offset: where
// a probe that follows the servo's shifted path is.
void pressShiftedAt(ScriptedRobot& robot, const ControlLoop& loop, double s, double depth,
                    double force) {
  const Eigen::Quaterniond q = loop.plan().orientation(s);
  const Eigen::Vector2d offset = loop.status().path_offset;
  robot.place({loop.path().position(s) + q * Eigen::Vector3d(0.0, offset.x(), offset.y() + depth), q});
  robot.press(force);
}

// The contact reference minus the unshifted path point at s, in the path frame (m).
Eigen::Vector3d referenceFromPath(const ControlLoop& loop, double s) {
  const Eigen::Quaterniond q = loop.plan().orientation(s);
  return q.conjugate() * (loop.status().reference.position - loop.path().position(s));
}

TEST_F(StateMachineTest, ThePathOffsetShiftsTheHoldAtASiteAtItsRateAndWithinItsTotal) {
  // The compression hold at a site (SWEEP with s_start = s_end): a 30 mm lateral wish moves the
  // reference along y_P of the path frame at 10 mm/s and stops at the 25 mm total.
  pressAt(0.4, 0.004, 6.0);
  command(of(ExamMode::kLand, 6.0, 0.4));
  command(of(ExamMode::kSweep, 6.0, 0.4, 0.4));
  ASSERT_TRUE(loop_->pathOffsetInbox().tryPush({0.030, 0.0, clears()}));
  const double start = robot_.state().time;
  double previous = 0.0;
  while (robot_.state().time - start < 1.0 - 1e-9) {
    tick();
    pressShiftedAt(robot_, *loop_, 0.4, 0.004, 6.0);
    const double lateral = loop_->status().path_offset.x();
    ASSERT_LE(lateral - previous, config_.path_offset.max_rate * 0.001 * (1.0 + 1e-9));
    previous = lateral;
  }
  EXPECT_NEAR(loop_->status().path_offset.x(), 0.010, 1e-9);  // 1 s at 10 mm/s
  EXPECT_NEAR(referenceFromPath(*loop_, 0.4).y(), 0.010, 1e-6);
  for (int k = 0; k < 2000; ++k) {
    tick();
    pressShiftedAt(robot_, *loop_, 0.4, 0.004, 6.0);
  }
  EXPECT_NEAR(loop_->status().path_offset.x(), config_.path_offset.max_total, 1e-12);
  EXPECT_NEAR(referenceFromPath(*loop_, 0.4).y(), config_.path_offset.max_total, 1e-6);
  EXPECT_EQ(loop_->status().mode, ExamMode::kSweep);
  EXPECT_EQ(loop_->status().fault_flags, 0);
}

TEST_F(StateMachineTest, ThePathOffsetMovesTheVirtualFixturesPathAndTheDepthAlongTheProbeAxis) {
  pressAt(0.4, 0.004, 4.0);
  command(interactAt(0.4, 4.0));
  ASSERT_EQ(loop_->status().mode, ExamMode::kInteract);
  for (int k = 0; k < 100; ++k) {  // the takeover's continuity offset (µm) decays meanwhile
    tick();
    pressShiftedAt(robot_, *loop_, loop_->status().s, 0.004, 4.0);
  }
  const Eigen::Vector3d before = referenceFromPath(*loop_, loop_->status().s);
  ASSERT_TRUE(loop_->pathOffsetInbox().tryPush({-0.003, 0.004, clears()}));  // 5 mm: 0.5 s
  for (int k = 0; k < 600; ++k) {
    tick();
    pressShiftedAt(robot_, *loop_, loop_->status().s, 0.004, 4.0);
  }
  EXPECT_NEAR(loop_->status().path_offset.x(), -0.003, 1e-12);
  EXPECT_NEAR(loop_->status().path_offset.y(), 0.004, 1e-12);
  const Eigen::Vector3d after = referenceFromPath(*loop_, loop_->status().s);
  EXPECT_NEAR(after.y() - before.y(), -0.003, 1e-6);
  // The depth shifts the point the force law presses from: it follows it (z_f trims the force,
  // which the probe placed here keeps at f_d).
  EXPECT_NEAR(after.z() - before.z(), 0.004, 2e-4);
  EXPECT_EQ(loop_->status().mode, ExamMode::kInteract);
  EXPECT_EQ(loop_->status().fault_flags, 0);
}

TEST_F(StateMachineTest, ARetractAndANewPathClearThePathOffsetAndAWishSentBeforeIsIgnored) {
  pressAt(0.4, 0.004, 6.0);
  command(of(ExamMode::kLand, 6.0, 0.4));
  const std::int64_t first = clears();  // the path in use was a clear too
  ASSERT_TRUE(loop_->pathOffsetInbox().tryPush({0.002, 0.0, first}));
  for (int k = 0; k < 300; ++k) {
    tick();
    pressShiftedAt(robot_, *loop_, 0.4, 0.004, 6.0);
  }
  ASSERT_NEAR(loop_->status().path_offset.x(), 0.002, 1e-12);
  command(of(ExamMode::kRetract));
  EXPECT_EQ(loop_->status().path_offset, Eigen::Vector2d::Zero());
  EXPECT_EQ(clears(), first + 1);
  ASSERT_TRUE(loop_->pathOffsetInbox().tryPush({0.002, 0.0, first}));  // sent before the RETRACT
  tick();
  EXPECT_EQ(loop_->status().stale_path_offsets, 1);
  EXPECT_EQ(loop_->status().path_offset, Eigen::Vector2d::Zero());
  ASSERT_TRUE(loop_->pathOffsetInbox().tryPush({0.002, 0.0, first + 1}));
  for (int k = 0; k < 100; ++k) tick();
  EXPECT_NEAR(loop_->status().path_offset.x(), 0.001, 1e-12);
  command(of(ExamMode::kHold));
  PathModelData data = path_.data();
  data.id = path_.id() + 1;
  pushPlan(PathModel(data));
  tick();
  ASSERT_EQ(loop_->path().id(), data.id);
  EXPECT_EQ(loop_->status().path_offset, Eigen::Vector2d::Zero());
  EXPECT_EQ(clears(), first + 2);
}

TEST_F(StateMachineTest, ATickWithAPathOffsetInContactDoesNotAllocate) {
  pressAt(0.4, 0.004, 6.0);
  command(of(ExamMode::kLand, 6.0, 0.4));
  command(of(ExamMode::kSweep, 6.0, 0.4, 0.5));
  tick();
  ASSERT_TRUE(allocationCounterWorks());
  EXPECT_EQ(allocationsDuring([&] {
              for (int k = 0; k < 200; ++k) {
                loop_->pathOffsetInbox().tryPush({0.00001 * k, 0.0, clears()});
                tick();
              }
            }),
            0);
  EXPECT_GT(loop_->status().path_offset.x(), 0.0);
}

}  // namespace
}  // namespace robdvt
