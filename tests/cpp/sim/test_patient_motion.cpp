// Simulated patient motion (sim/patient_motion.h): the scenario parser and its errors, the
// composition of motions about the arm's own frame, flinches, and that the tissue contact, the
// ultrasound truth and the world's phantom body all follow the one pose T_B_A.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "allocation_counter.h"
#include "closed_loop_harness.h"
#include "robdvt/sim/patient_motion.h"
#include "robdvt/sim/ultrasound_simulator.h"

namespace robdvt {
namespace {

using testing::ClosedLoop;

constexpr double kDeg = M_PI / 180.0;

// The issue's example scenario, verbatim.
const char* kIssueExample = R"(motion:
  - {at: 40.0, step: {translate: [0.0, 0.008, 0.0], rotate_deg: [0.0, 0.0, 4.0]}, duration: 0.3}
  - {at: 60.0, drift: {velocity: [0.0005, 0.0, 0.0], angular_deg_s: [0.0, 0.0, 0.0]}, duration: 20.0}
  - {at: 0.0, periodic: {amplitude: [0.0, 0.0, 0.002], frequency: 0.25}, duration: 1.0e9}
  - {flinch: {above_force: 9.0, translate: [0.0, 0.0, -0.005], duration: 0.2, once: true}}
)";

Phantom defaultPhantom() { return Phantom::fromFile("models/phantoms/default.yaml"); }

// The scenario `yaml` played on the default phantom.
PatientMotion play(const std::string& yaml) {
  return PatientMotion(parseMotionScenario(yaml, "test.yaml"), defaultPhantom());
}

Eigen::Vector3d transform(const Pose& T, const Eigen::Vector3d& p) { return T.position + T.orientation * p; }

// The message parseMotionScenario throws for `yaml` (fails the test if it does not throw).
std::string parseError(const std::string& yaml) {
  try {
    parseMotionScenario(yaml, "bad.yaml");
  } catch (const MotionScenarioError& error) {
    return error.what();
  }
  ADD_FAILURE() << "accepted:\n" << yaml;
  return "";
}

TEST(MotionScenario, ReadsTheIssuesExampleWithItsUnits) {
  const MotionScenario s = parseMotionScenario(kIssueExample, "example.yaml");
  ASSERT_EQ(s.count, 4);
  EXPECT_EQ(s.entries[0].kind, MotionKind::kStep);
  EXPECT_DOUBLE_EQ(s.entries[0].at, 40.0);
  EXPECT_DOUBLE_EQ(s.entries[0].duration, 0.3);
  EXPECT_DOUBLE_EQ(s.entries[0].translation.y(), 0.008);
  EXPECT_DOUBLE_EQ(s.entries[0].rotation.z(), 4.0 * kDeg);
  EXPECT_EQ(s.entries[1].kind, MotionKind::kDrift);
  EXPECT_DOUBLE_EQ(s.entries[1].translation.x(), 0.0005);
  EXPECT_EQ(s.entries[2].kind, MotionKind::kPeriodic);
  EXPECT_DOUBLE_EQ(s.entries[2].frequency, 0.25);
  EXPECT_EQ(s.entries[3].kind, MotionKind::kFlinch);
  EXPECT_DOUBLE_EQ(s.entries[3].above_force, 9.0);
  EXPECT_DOUBLE_EQ(s.entries[3].duration, 0.2);
  EXPECT_TRUE(s.entries[3].once);
  EXPECT_TRUE(parseMotionScenario("motion: []\n", "still.yaml").still());
}

TEST(MotionScenario, EveryShippedScenarioLoads) {
  for (const char* name : {"still", "step_10mm_lateral_sweep", "step_10mm_compression",
                           "step_20mm_10deg_between_sites", "drift_2mm_s_20s", "breathing_2mm_0p25hz",
                           "flinch_5mm_above_9n"}) {
    const std::string path = std::string("scenarios/motion/") + name + ".yaml";
    EXPECT_NO_THROW(loadMotionScenario(path)) << path;
  }
}

TEST(MotionScenario, ErrorsNameTheFileAndTheField) {
  const struct {
    const char* yaml;
    const char* expected;
  } cases[] = {
      {"motion:\n  - {step: {translate: [0, 0.01, 0]}, duration: 0.3}\n", "field 'motion[0].at': missing"},
      {"motion:\n  - {at: 1, step: {translate: [0, 0.01, 0]}}\n", "field 'motion[0].duration': missing"},
      {"motion:\n  - {at: 1, step: {translate: [0, 0.01]}, duration: 0.3}\n",
       "field 'motion[0].step.translate': expected a list of 3 numbers"},
      {"motion:\n  - {at: 1, step: {shift: [0, 0.01, 0]}, duration: 0.3}\n",
       "field 'motion[0].step.shift': unknown field"},
      {"motion:\n  - {at: 1, step: {translate: [0, 0.5, 0]}, duration: 0.3}\n",
       "field 'motion[0].step.translate': expected a list of 3 numbers, each a number in [-0.1, 0.1]"},
      {"motion:\n  - {at: 1, step: {translate: [0, 0.01, 0]}, drift: {velocity: [0, 0, 0.001]}, duration: 0.3}\n",
       "field 'motion[0]': more than one motion"},
      {"motion:\n  - {at: 1, duration: 0.3}\n", "field 'motion[0]': no motion"},
      {"motion:\n  - {at: 0, periodic: {amplitude: [0, 0, 0.002], frequency: 0}, duration: 10}\n",
       "field 'motion[0].periodic.frequency'"},
      {"motion:\n  - {at: 0, periodic: {amplitude: [0, 0, 0.002], frequency: 0.25}, duration: 1}\n",
       "field 'motion[0].duration': shorter than one period"},
      {"motion:\n  - {flinch: {translate: [0, 0, -0.005], duration: 0.2}}\n",
       "field 'motion[0].flinch.above_force': missing"},
      {"motion:\n  - {flinch: {above_force: 9, translate: [0, 0, -0.005], duration: 0.2, once: maybe}}\n",
       "field 'motion[0].flinch.once': expected true or false"},
      {"motion:\n  - {at: 1, step: {translate: [0, 0, 0]}, duration: 0.3}\n",
       "field 'motion[0].step': moves nothing"},
      {"motion:\n  - {at: 1, step: {translate: [0, 0.01, 0]}, duration: 0.001}\n",
       "field 'motion[0].duration': expected a number in [0.01"},
      {"moves: []\n", "field 'moves': unknown field"},
      {"motion: {at: 1}\n", "field 'motion': expected a list"},
      {"[1, 2]\n", "expected a mapping with the field 'motion'"},
  };
  for (const auto& c : cases) {
    const std::string message = parseError(c.yaml);
    EXPECT_NE(message.find("bad.yaml: "), std::string::npos) << message;
    EXPECT_NE(message.find(c.expected), std::string::npos) << "expected '" << c.expected << "' in: " << message;
  }
  try {
    loadMotionScenario("no/such/motion.yaml");
    ADD_FAILURE() << "a missing file was accepted";
  } catch (const MotionScenarioError& error) {
    EXPECT_NE(std::string(error.what()).find("no/such/motion.yaml"), std::string::npos);
  }
}

TEST(PatientMotion, TheStillPatientIsExactlyTheIdentity) {
  const PatientMotion still;
  const Pose pose = still.pose(12.5);
  EXPECT_TRUE(pose.position.isZero(0.0));
  EXPECT_EQ(pose.orientation.coeffs(), Eigen::Quaterniond::Identity().coeffs());
  EXPECT_TRUE((PhantomPose{pose, Vector6d::Zero()}).atRest());
  // A scenario before its first motion: the identity too.
  const Phantom phantom = defaultPhantom();
  const PatientMotion later(parseMotionScenario(
      "motion:\n  - {at: 40, step: {translate: [0, 0.008, 0], rotate_deg: [0, 0, 4]}, duration: 0.3}\n", "x"), phantom);
  EXPECT_TRUE((PhantomPose{later.pose(39.9), Vector6d::Zero()}).atRest());
  EXPECT_FALSE((PhantomPose{later.pose(40.1), Vector6d::Zero()}).atRest());
}

TEST(PatientMotion, StepAndPeriodicAddUp) {
  const Phantom phantom = defaultPhantom();
  const PatientMotion motion = play(R"(motion:
  - {at: 1.0, step: {translate: [0.0, 0.01, 0.0]}, duration: 0.5}
  - {at: 0.0, periodic: {amplitude: [0.0, 0.0, 0.002], frequency: 0.25}, duration: 1.0e9}
)");
  EXPECT_DOUBLE_EQ(minimumJerk(0.5), 0.5);
  EXPECT_DOUBLE_EQ(minimumJerk(-1.0), 0.0);
  EXPECT_DOUBLE_EQ(minimumJerk(2.0), 1.0);
  // t = 3 s: the step is done (10 mm along y_K), the breathing at sin(1.5π) = −1.
  ArmDisplacement d = motion.displacement(3.0);
  EXPECT_NEAR(d.translation.x(), 0.0, 1e-15);
  EXPECT_NEAR(d.translation.y(), 0.010, 1e-15);
  EXPECT_NEAR(d.translation.z(), -0.002, 1e-15);
  // Half way through the step (t = 1.25 s): half of it, plus sin(2π·0.25·1.25).
  d = motion.displacement(1.25);
  EXPECT_NEAR(d.translation.y(), 0.005, 1e-15);
  EXPECT_NEAR(d.translation.z(), 0.002 * std::sin(2.0 * M_PI * 0.25 * 1.25), 1e-15);
  // In B: y_K is the lateral direction n of the arm, z_K is up.
  const Pose pose = motion.pose(3.0);
  const Eigen::Vector3d p(0.5, -0.1, 0.03);
  const Eigen::Vector3d expected = p + 0.010 * phantom.lateralDirection() - 0.002 * Eigen::Vector3d::UnitZ();
  EXPECT_LT((transform(pose, p) - expected).norm(), 1e-15);
}

TEST(PatientMotion, RotationsTurnAboutTheArmsOwnFrameWhereTheArmIs) {
  const Phantom phantom = defaultPhantom();
  const auto& o = phantom.spec().arm.origin;
  const Eigen::Vector3d origin(o[0], o[1], o[2]);
  const Eigen::Vector3d& a = phantom.axisDirection();
  const Eigen::Vector3d& n = phantom.lateralDirection();
  // 10° about z_K after a 20 mm shift along x_K (both steps over the same 0.3 s).
  const PatientMotion motion(parseMotionScenario(R"(motion:
  - {at: 1.0, step: {translate: [0.02, 0.0, 0.0], rotate_deg: [0.0, 0.0, 10.0]}, duration: 0.3}
)", "turn.yaml"), phantom);
  const Pose pose = motion.pose(2.0);
  // K's origin moves by the translation only; a point d along the arm turns about it.
  const Eigen::Vector3d moved_origin = origin + 0.02 * a;
  EXPECT_LT((transform(pose, origin) - moved_origin).norm(), 1e-12);
  const double d = 0.2;
  const Eigen::Vector3d turned = moved_origin + d * (std::cos(10 * kDeg) * a + std::sin(10 * kDeg) * n);
  EXPECT_LT((transform(pose, origin + d * a) - turned).norm(), 1e-12);
  // A roll about x_K (the arm's axis) keeps the axis and turns the ridge sideways.
  const PatientMotion roll(parseMotionScenario(R"(motion:
  - {at: 0.0, step: {rotate_deg: [5.0, 0.0, 0.0]}, duration: 0.1}
)", "roll.yaml"), phantom);
  const Pose rolled = roll.pose(1.0);
  EXPECT_LT((transform(rolled, origin + d * a) - (origin + d * a)).norm(), 1e-12);
  const Eigen::Vector3d up = origin + 0.03 * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d expected_up =
      origin + 0.03 * (std::cos(5 * kDeg) * Eigen::Vector3d::UnitZ() - std::sin(5 * kDeg) * n);
  EXPECT_LT((transform(rolled, up) - expected_up).norm(), 1e-12);
}

TEST(PatientMotion, DriftAndPeriodicEndWhereTheirDurationSays) {
  const PatientMotion motion = play(R"(motion:
  - {at: 10.0, drift: {velocity: [0.002, 0.0, 0.0]}, duration: 20.0}
  - {at: 0.0, periodic: {amplitude: [0.0, 0.001, 0.0], frequency: 0.5}, duration: 5.5}
)");
  EXPECT_NEAR(motion.displacement(20.0).translation.x(), 0.020, 1e-15);
  EXPECT_NEAR(motion.displacement(45.0).translation.x(), 0.040, 1e-15);  // 2 mm/s for 20 s
  // The periodic runs 2 whole periods of its 5.5 s (to 4 s), then rests at 0.
  EXPECT_NEAR(motion.displacement(3.5).translation.y(), -0.001, 1e-15);
  EXPECT_EQ(motion.displacement(4.5).translation.y(), 0.0);
}

TEST(PatientMotion, AFlinchFiresOnceAboveItsForce) {
  const Phantom phantom = defaultPhantom();
  PatientMotion once(parseMotionScenario(
      "motion:\n  - {flinch: {above_force: 9.0, translate: [0, 0, -0.005], duration: 0.2}}\n", "f.yaml"), phantom);
  once.noteContactForce(1.0, 8.99);
  EXPECT_EQ(once.flinchFirings(0), 0);
  EXPECT_EQ(once.displacement(1.5).translation.z(), 0.0);
  once.noteContactForce(2.0, 9.01);
  EXPECT_EQ(once.flinchFirings(0), 1);
  EXPECT_NEAR(once.displacement(2.1).translation.z(), -0.0025, 1e-15);
  once.noteContactForce(3.0, 2.0);
  once.noteContactForce(4.0, 12.0);
  EXPECT_EQ(once.flinchFirings(0), 1);
  EXPECT_NEAR(once.displacement(5.0).translation.z(), -0.005, 1e-15);
  once.reset();
  EXPECT_EQ(once.flinchFirings(0), 0);
  EXPECT_EQ(once.displacement(5.0).translation.z(), 0.0);

  // once: false re-arms below the force after the step ended, each firing adding a step.
  PatientMotion again(parseMotionScenario(
      "motion:\n  - {at: 1.0, flinch: {above_force: 9.0, translate: [0, 0, -0.005], duration: 0.2, once: false}}\n",
      "f.yaml"), phantom);
  again.noteContactForce(0.5, 10.0);  // before `at`: not armed yet
  EXPECT_EQ(again.flinchFirings(0), 0);
  again.noteContactForce(1.0, 10.0);
  again.noteContactForce(1.1, 5.0);   // the step is still running: stays disarmed
  again.noteContactForce(1.15, 10.0);
  EXPECT_EQ(again.flinchFirings(0), 1);
  again.noteContactForce(1.3, 5.0);
  again.noteContactForce(1.4, 10.0);
  EXPECT_EQ(again.flinchFirings(0), 2);
  EXPECT_NEAR(again.displacement(2.0).translation.z(), -0.010, 1e-15);
}

TEST(PatientMotion, PoseAndFlinchesDoNotAllocate) {
  ASSERT_TRUE(allocationCounterWorks());
  const Phantom phantom = defaultPhantom();
  PatientMotion motion(parseMotionScenario(kIssueExample, "example.yaml"), phantom);
  Pose pose;
  EXPECT_EQ(allocationsDuring([&] {
              for (int i = 0; i < 1000; ++i) {
                pose = motion.pose(40.0 + 0.001 * i);
                motion.noteContactForce(40.0 + 0.001 * i, 9.5);
              }
            }),
            0);
  EXPECT_EQ(motion.flinchFirings(3), 1);
  EXPECT_TRUE(pose.position.allFinite());
}

// The probe at 2 N on the skin over the vein (open), then the same relative pose on the moved phantom.
class MovedPhantom : public ::testing::Test {
 protected:
  MovedPhantom() : phantom_(defaultPhantom()), tissue_(phantom_, probeContactParams(phantom_)) {
    probe_ = placeProbeOnOraclePath(phantom_, tissue_, 0.5, 2.0, 0.0, rest_);
    motion_.T_B_A.position = Eigen::Vector3d(0.004, -0.010, 0.002);
    motion_.T_B_A.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(6 * kDeg, Eigen::Vector3d(0.2, 0.3, 1.0).normalized()));
  }
  Pose moved(const Pose& p) const {
    return {transform(motion_.T_B_A, p.position), motion_.T_B_A.orientation * p.orientation};
  }
  Phantom phantom_;
  TissueContact tissue_;
  TissueContactState rest_;
  Pose probe_;
  PhantomPose motion_;
};

TEST_F(MovedPhantom, TheContactFollowsThePose) {
  const Pose probe = moved(probe_);
  TissueContactState state;
  tissue_.compute(probe.position, probe.orientation.toRotationMatrix(), Vector6d::Zero(), motion_, state);
  EXPECT_TRUE(state.in_contact);
  EXPECT_NEAR(state.indentation, rest_.indentation, 1e-12);
  EXPECT_NEAR(state.normal_force, rest_.normal_force, 1e-9);
  EXPECT_LT((state.force - motion_.T_B_A.orientation * rest_.force).norm(), 1e-9);
  EXPECT_LT((state.torque - motion_.T_B_A.orientation * rest_.torque).norm(), 1e-9);
  // The probe left where it was is no longer at 2 N: the contact is not the still one.
  tissue_.compute(probe_.position, probe_.orientation.toRotationMatrix(), Vector6d::Zero(), motion_, state);
  EXPECT_GT(std::abs(state.normal_force - rest_.normal_force), 1.0);
}

TEST_F(MovedPhantom, DampingSeesTheProbesMotionAgainstTheSkin) {
  // The phantom moves at 20 mm/s along z and turns at 0.1 rad/s; a probe carried with it (its
  // twist the tissue's at the TCP) feels no damping, one held still feels the tissue's rate.
  PhantomPose moving = motion_;
  moving.twist << 0.0, 0.0, 0.02, 0.0, 0.0, 0.1;
  const Pose probe = moved(probe_);
  Vector6d carried;
  carried.head<3>() = moving.twist.head<3>() + moving.twist.tail<3>().cross(probe.position - moving.T_B_A.position);
  carried.tail<3>() = moving.twist.tail<3>();
  TissueContactState with, held;
  tissue_.compute(probe.position, probe.orientation.toRotationMatrix(), carried, moving, with);
  EXPECT_NEAR(with.normal_force, rest_.normal_force, 1e-9);
  tissue_.compute(probe.position, probe.orientation.toRotationMatrix(), Vector6d::Zero(), moving, held);
  EXPECT_GT(held.normal_force, rest_.normal_force + 0.1);  // the skin presses up into the probe
}

TEST_F(MovedPhantom, TheUltrasoundTruthFollowsThePose) {
  UltrasoundSimulator us(phantom_, tissue_, ultrasoundGeometry(phantom_.spec()));
  UltrasoundFrame still, carried, left;
  us.simulate(probe_, rest_, still, 0.0);
  ASSERT_TRUE(still.vein.visible);
  ASSERT_GT(still.mask_pixels, 100);
  // Probe and phantom moved together: the same image, the truth moved with the pose.
  const Pose probe = moved(probe_);
  TissueContactState contact;
  tissue_.compute(probe.position, probe.orientation.toRotationMatrix(), Vector6d::Zero(), motion_, contact);
  us.simulate(probe, motion_.T_B_A, contact, carried, 0.0);
  ASSERT_TRUE(carried.vein.visible);
  EXPECT_LT((carried.vein.center_px - still.vein.center_px).norm(), 1e-6);
  EXPECT_LT((carried.vein.center_B - transform(motion_.T_B_A, still.vein.center_B)).norm(), 1e-9);
  EXPECT_LT((carried.vein.rest_center_B - transform(motion_.T_B_A, still.vein.rest_center_B)).norm(), 1e-9);
  EXPECT_LT((carried.mask_centroid_B - transform(motion_.T_B_A, still.mask_centroid_B)).norm(), 1e-9)
;
  int differing = 0;
  for (std::size_t i = 0; i < still.image.size(); ++i) differing += std::abs(still.image[i] - carried.image[i]) > 1;
  EXPECT_LT(differing, static_cast<int>(still.image.size() / 1000));  // rounding at a few pixels
}

TEST_F(MovedPhantom, TheVeinMovesInTheImageByALateralStep) {
  // The phantom steps 3 mm along its lateral direction n under a probe held still (at 2 N: it
  // stays in contact); the vein's centre moves across the image by the step's component along
  // y_P. Tolerance 0.25 mm: the skin under the face is not the same after the step, so the
  // indentation (which displaces the vein) changes a little.
  UltrasoundSimulator us(phantom_, tissue_, ultrasoundGeometry(phantom_.spec()));
  UltrasoundFrame still, stepped;
  us.simulate(probe_, rest_, still, 0.0);
  PhantomPose step;
  step.T_B_A.position = 0.003 * phantom_.lateralDirection();
  TissueContactState contact;
  tissue_.compute(probe_.position, probe_.orientation.toRotationMatrix(), Vector6d::Zero(), step, contact);
  ASSERT_TRUE(contact.in_contact);
  us.simulate(probe_, step.T_B_A, contact, stepped, 0.0);
  ASSERT_TRUE(stepped.vein.visible);
  const UltrasoundGeometry& g = us.geometry();
  const double along_y = 0.003 * phantom_.lateralDirection().dot(probe_.orientation * Eigen::Vector3d::UnitY());
  ASSERT_GT(std::abs(along_y), 0.0025);  // the oracle path scans across the vein
  const double moved = (stepped.vein.center_px.y() - still.vein.center_px.y()) * g.colSpacing();
  EXPECT_NEAR(moved, along_y, 0.00025);
}

TEST(PatientMotionWorld, AScenarioThatHasNotStartedLeavesTheWorldBitForBitStill) {
  ClosedLoop still, waiting;
  waiting.world_->setPatientMotion(parseMotionScenario(
      "motion:\n  - {at: 100.0, step: {translate: [0, 0.01, 0]}, duration: 0.3}\n", "later.yaml"));
  for (ClosedLoop* loop : {&still, &waiting}) {
    loop->usePlannedPath("tests/data/oracle_path_default.json");
    loop->tare();
    loop->command(ClosedLoop::move(loop->above(0.3, 0.01)));
    ASSERT_LT(loop->runUntilDone(20.0), 20.0);
    loop->command(ClosedLoop::land(6.0, 0.3));
    loop->run(3.0);
  }
  ASSERT_GT(still.world_->tissueContact().normal_force, 0.5);
  EXPECT_EQ(still.robot_->state().q, waiting.robot_->state().q);
  EXPECT_EQ(still.robot_->state().ft_wrench_S, waiting.robot_->state().ft_wrench_S);
  EXPECT_EQ(still.world_->tissueContact().force, waiting.world_->tissueContact().force);
}

TEST(PatientMotionWorld, ThePhantomBodyAndItsTwistFollowTheScenario) {
  ClosedLoop loop;
  loop.world_->setPatientMotion(parseMotionScenario(
      "motion:\n  - {at: 0.5, drift: {velocity: [0.002, 0.001, 0.0], angular_deg_s: [0, 0, 2.0]}, duration: 10}\n",
      "drift.yaml"));
  loop.run(1.5);
  MujocoWorld& world = *loop.world_;
  const PhantomPose& pose = world.phantomPose();
  const Pose expected = world.patientMotion().pose(world.time());
  EXPECT_LT((pose.T_B_A.position - expected.position).norm(), 1e-15);
  const Phantom& phantom = world.phantom();
  const Eigen::Vector3d v_K = 0.002 * phantom.axisDirection() + 0.001 * phantom.lateralDirection();
  // Twist of A: ω = 2°/s about z; A's origin moves with K's origin (v_K) plus ω × (0 − K's origin).
  const auto& o = phantom.spec().arm.origin;
  const Eigen::Vector3d omega(0.0, 0.0, 2.0 * kDeg);
  const Eigen::Vector3d origin_now = transform(pose.T_B_A, Eigen::Vector3d(o[0], o[1], o[2]));
  const Eigen::Vector3d v_A = v_K + omega.cross(pose.T_B_A.position - origin_now);
  EXPECT_LT((pose.twist.tail<3>() - omega).norm(), 1e-9);
  EXPECT_LT((pose.twist.head<3>() - v_A).norm(), 1e-6);
  // The mocap body carries the heightfield and the stickers: the rendered scene follows.
  const mjModel* m = world.model();
  const mjData* d = world.data();
  const int body = mj_name2id(m, mjOBJ_BODY, MujocoWorld::kPhantomBody);
  const int sticker = mj_name2id(m, mjOBJ_GEOM, "sticker_start");
  // Its kinematics are those of the last step's start (the pose one period ago).
  const Pose previous = world.patientMotion().pose(world.time() - world.period());
  const Eigen::Vector3d body_pos(d->xpos[3 * body], d->xpos[3 * body + 1], d->xpos[3 * body + 2]);
  EXPECT_LT((body_pos - previous.position).norm(), 1e-12);
  const Eigen::Vector3d sticker_pos(d->geom_xpos[3 * sticker], d->geom_xpos[3 * sticker + 1],
                                    d->geom_xpos[3 * sticker + 2]);
  EXPECT_LT((sticker_pos - transform(previous, phantom.stickerCenter(true))).norm(), 1e-9);
  // The phantom's geoms make no MuJoCo contact with the table (excluded).
  EXPECT_EQ(d->ncon, 0);
}

TEST(PatientMotionWorld, AFlinchFiresOnceWhenTheProbePressesAboveItsForce) {
  ClosedLoop loop;
  loop.world_->setPatientMotion(parseMotionScenario(
      "motion:\n  - {flinch: {above_force: 4.0, translate: [0, 0, -0.003], duration: 0.2}}\n", "flinch.yaml"));
  loop.usePlannedPath("tests/data/oracle_path_default.json");
  loop.tare();
  loop.command(ClosedLoop::move(loop.above(0.3, 0.01)));
  ASSERT_LT(loop.runUntilDone(20.0), 20.0);
  EXPECT_EQ(loop.world_->patientMotion().flinchFirings(0), 0);
  loop.command(ClosedLoop::land(6.0, 0.3));
  loop.run(6.0);
  EXPECT_EQ(loop.world_->patientMotion().flinchFirings(0), 1);
  EXPECT_NEAR(loop.world_->phantomPose().T_B_A.position.z(), -0.003, 1e-12);
  EXPECT_GT(loop.watch().max_true_force, 4.0);
  EXPECT_NEAR(loop.status().f, 6.0, 0.5);  // the controller followed the arm down
}

}  // namespace
}  // namespace robdvt
