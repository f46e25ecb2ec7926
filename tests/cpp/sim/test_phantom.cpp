// Phantom spec parsing/validation and the phantom's analytic geometry, including the MuJoCo hfield
// layout (checked against mj_ray on MuJoCo 2.2.2).
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "robdvt/sim/phantom.h"
#include "robdvt/sim/phantom_spec.h"

namespace robdvt {
namespace {

const std::string kDefaultSpecPath = std::string(ROBDVT_SOURCE_DIR) + "/models/phantoms/default.yaml";
const std::string kBadSpecDir = std::string(ROBDVT_SOURCE_DIR) + "/tests/data/phantoms/";

// First bump of the default spec (seed 7), recorded from this implementation.
constexpr double kGoldenBump0X = 0.50253211085405514;
constexpr double kGoldenBump0Y = -0.045047360892992522;
constexpr double kGoldenBump0Amplitude = 0.0019849421015368882;

std::string specErrorMessage(const std::string& yaml) {
  try {
    parsePhantomSpec(yaml, "test.yaml");
  } catch (const PhantomSpecError& error) {
    return error.what();
  }
  return "<no error>";
}

void expectSpecError(const std::string& yaml, std::initializer_list<std::string> fragments) {
  const std::string message = specErrorMessage(yaml);
  for (const std::string& fragment : fragments) {
    EXPECT_NE(message.find(fragment), std::string::npos)
        << "YAML:\n" << yaml << "\nmessage: " << message << "\nmissing: " << fragment;
  }
}

// The same for a spec that parses but whose phantom cannot be built (the constructor checks the
// vessels' clearances along the arm).
void expectPhantomError(const std::string& yaml, std::initializer_list<std::string> fragments) {
  std::string message = "<no error>";
  try {
    Phantom::fromYaml(yaml, "test.yaml");
  } catch (const PhantomSpecError& error) {
    message = error.what();
  }
  for (const std::string& fragment : fragments) {
    EXPECT_NE(message.find(fragment), std::string::npos)
        << "YAML:\n" << yaml << "\nmessage: " << message << "\nmissing: " << fragment;
  }
}

PhantomSpec specWithoutBumps() {
  PhantomSpec spec;
  spec.arm.bumps.count = 0;
  return spec;
}

// ------------------------------------------------------------------ spec

TEST(PhantomSpec, DefaultsAreTheDesignValues) {
  const PhantomSpec spec;
  EXPECT_EQ(spec.name, "default-arm");
  EXPECT_EQ(spec.seed, 7u);
  EXPECT_EQ(spec.arm.origin, (std::array<double, 3>{0.50, -0.18, 0.0}));
  EXPECT_EQ(spec.arm.yaw_deg, 90.0);
  EXPECT_EQ(spec.arm.length, 0.34);
  EXPECT_EQ(spec.arm.radius, (std::array<double, 2>{0.045, 0.038}));
  EXPECT_EQ(spec.arm.flatten, 0.85);
  EXPECT_EQ(spec.arm.bumps.count, 12);
  EXPECT_EQ(spec.arm.bumps.amplitude, 0.003);
  EXPECT_EQ(spec.arm.bumps.width, 0.02);
  EXPECT_EQ(spec.arm.stiffness, 1500.0);
  EXPECT_EQ(spec.arm.damping, 30.0);
  EXPECT_EQ(spec.vein.radius, 0.003);
  EXPECT_EQ(spec.vein.depth, (std::vector<double>{0.014, 0.012, 0.018}));
  EXPECT_EQ(spec.vein.lateral, (std::vector<double>{-0.010, 0.006, 0.012}));
  EXPECT_EQ(spec.vein.collapse_force, 4.0);
  EXPECT_EQ(spec.artery.radius, 0.0022);
  EXPECT_EQ(spec.artery.lateral_from_vein, 0.008);
  EXPECT_EQ(spec.artery.depth_from_vein, 0.004);
  ASSERT_EQ(spec.thrombi.size(), 1u);
  EXPECT_EQ(spec.thrombi[0].from, 0.55);
  EXPECT_EQ(spec.thrombi[0].to, 0.70);
  EXPECT_EQ(spec.thrombi[0].residual_open, 0.8);
  EXPECT_EQ(spec.stickers.start, 0.08);
  EXPECT_EQ(spec.stickers.end, 0.92);
  EXPECT_EQ(spec.sensors.depth_noise, 0.001);
  EXPECT_EQ(spec.sensors.ft.force_noise, 0.02);
  EXPECT_EQ(spec.sensors.ft.torque_noise, 0.002);
  EXPECT_EQ(spec.sensors.ft.force_drift, 0.005);
  EXPECT_EQ(spec.sensors.ft.torque_drift, 0.0002);
  EXPECT_EQ(spec.sensors.ft.initial_bias, (Vector6d() << 0.4, -0.3, 0.6, 0.01, -0.008, 0.005).finished());
  EXPECT_EQ(spec.sensors.ft.bandwidth, 100.0);
  EXPECT_EQ(spec.sensors.joint_torque.noise, 0.05);
  EXPECT_EQ(spec.sensors.joint_torque.estimate_bandwidth, 30.0);
  EXPECT_EQ(spec.sensors.hand_eye_error.translation, 0.002);
  EXPECT_EQ(spec.sensors.hand_eye_error.rotation_deg, 0.5);
  EXPECT_EQ(spec.tissue.growth, 60.0);
  EXPECT_EQ(spec.tissue.relaxation.fraction, 0.2);
  EXPECT_EQ(spec.tissue.relaxation.time_constant, 1.0);
  EXPECT_EQ(spec.tissue.variation.along, 0.15);
  EXPECT_EQ(spec.tissue.variation.around, 0.10);
  EXPECT_FALSE(spec.plant.ideal);
  // Gaz et al. 2019's sigmoid friction: coulomb = phi1/2, velocity = 2/phi2 (4 digits), offset = phi3.
  const std::array<double, 7> phi1{0.54615, 0.87224, 0.64068, 1.2794, 0.83904, 0.30301, 0.56489};
  const std::array<double, 7> phi2{5.1181, 9.0657, 10.136, 5.5903, 8.3469, 17.133, 10.336};
  const std::array<double, 7> phi3{0.039533, 0.025882, -0.04607, 0.036194, 0.026226, -0.021047, 0.0035526};
  for (int j = 0; j < 7; ++j) {
    EXPECT_DOUBLE_EQ(spec.plant.friction.coulomb[j], phi1[j] / 2) << j;
    EXPECT_NEAR(spec.plant.friction.velocity[j], 2.0 / phi2[j], 5e-5) << j;
    EXPECT_EQ(spec.plant.friction.offset[j], phi3[j]) << j;
    EXPECT_EQ(spec.plant.friction.viscous[j], 0.0) << j;
  }
  // A quarter of Franka's reflected FR3 inertias (0.605721456, 0.462474144, 0.205544064 kg·m²).
  const std::array<double, 7> reflected{0.605721456, 0.605721456, 0.462474144, 0.462474144,
                                        0.205544064, 0.205544064, 0.205544064};
  for (int j = 0; j < 7; ++j) EXPECT_NEAR(spec.plant.rotor_inertia[j], reflected[j] / 4, 1e-4) << j;
  EXPECT_EQ(spec.plant.payload_error.mass, 0.005);
  EXPECT_EQ(spec.plant.payload_error.com, (std::array<double, 3>{0.002, -0.002, 0.004}));
}

TEST(PhantomSpec, DefaultFileAndEmptyTextGiveTheDefaults) {
  EXPECT_EQ(loadPhantomSpec(kDefaultSpecPath), PhantomSpec{});
  EXPECT_EQ(parsePhantomSpec("", "empty.yaml"), PhantomSpec{});
  EXPECT_EQ(parsePhantomSpec("# only a comment\n", "comment.yaml"), PhantomSpec{});
}

TEST(PhantomSpec, MissingFieldsKeepTheirDefaults) {
  const PhantomSpec spec = parsePhantomSpec("arm: {length: 0.30}\nvein: {radius: 0.0025}\n", "partial.yaml");
  PhantomSpec expected;
  expected.arm.length = 0.30;
  expected.vein.radius = 0.0025;
  EXPECT_EQ(spec, expected);
  const PhantomSpec thrombus = parsePhantomSpec("thrombi: [{from: 0.2, to: 0.3}]\n", "t.yaml");
  ASSERT_EQ(thrombus.thrombi.size(), 1u);
  EXPECT_EQ(thrombus.thrombi[0].residual_open, 0.8);
  EXPECT_TRUE(parsePhantomSpec("thrombi: []\n", "none.yaml").thrombi.empty());
}

TEST(PhantomSpec, ToYamlRoundTrips) {
  EXPECT_EQ(parsePhantomSpec(toYaml(PhantomSpec{}), "round.yaml"), PhantomSpec{});
  PhantomSpec spec;
  spec.name = "odd \"name\": with\\ symbols";
  spec.seed = 18446744073709551615ull;
  spec.arm.yaw_deg = 1.0 / 3.0;
  spec.arm.origin = {0.1 + 0.2, -0.25, 0.012};
  spec.vein.depth = {0.011, 0.013, 0.0125, 0.016};
  spec.vein.lateral = {0.0, -0.004, 0.002, 0.008};
  spec.thrombi = {{0.1, 0.2, 0.0}, {0.3, 0.35, 1.0}};
  spec.sensors.ft.initial_bias << 0.5, -0.25, 1.0 / 3.0, 0.01, 0.0, -0.002;
  spec.sensors.ft.bandwidth = 250.0;
  spec.sensors.joint_torque.estimate_bandwidth = 12.5;
  spec.tissue.growth = 33.3;
  spec.tissue.relaxation = {0.125, 2.5};
  spec.tissue.variation = {0.3, 0.05};
  spec.plant.ideal = true;
  spec.plant.friction.viscous = {0.1, 0.2, 0.3, 0.4, 0.5, 0.55, 0.45};
  spec.plant.rotor_inertia[3] = 0.2;
  spec.plant.payload_error = {-0.0125, {0.001, 0.0, -0.003}};
  EXPECT_EQ(parsePhantomSpec(toYaml(spec), "round.yaml"), spec);
  spec.thrombi.clear();
  EXPECT_EQ(parsePhantomSpec(toYaml(spec), "round.yaml"), spec);
  // The anatomy of issue 23: other veins (one merging), artery pulse, thrombi in any vein with a
  // compliance, skin patches without gel, the scanner's presets.
  spec.vein.id = "basilic-1";
  PhantomVeinSpec paired = spec.vein;
  paired.id = "paired";
  for (double& u : paired.lateral) u += 0.016;
  PhantomVeinSpec tributary = spec.vein;
  tributary.id = "tributary";
  tributary.radius = 0.0017;
  for (double& u : tributary.lateral) u -= 0.009;
  tributary.from = 0.3;
  tributary.to = 0.9;
  tributary.merge_into = "basilic-1";
  tributary.merge_length = 1.0 / 7.0;
  spec.other_veins = {paired, tributary};
  spec.artery.pulse = 0.085;
  spec.artery.heart_rate_bpm = 101.5;
  spec.artery.collapse_force = 75.0;
  spec.thrombi = {{0.1, 0.2, 0.6, 0.45, "paired"}, {0.5, 0.6, 0.9, 0.0, ""}};
  spec.coupling_loss = {{0.2, 0.3, {-0.02, 0.005}, 0.0015}};
  spec.ultrasound = {0.07, -3.0};
  EXPECT_EQ(parsePhantomSpec(toYaml(spec), "round.yaml"), spec);
}

TEST(PhantomSpec, TheAnatomyFieldsAreValidatedByName) {
  const std::string pair = "other_veins: [{id: paired, depth: [0.014, 0.012, 0.018], lateral: [0.008, 0.022, 0.028]";
  EXPECT_NO_THROW(parsePhantomSpec(pair + "}]", "t.yaml"));
  expectSpecError("other_veins: [{id: paired, depth: [0.014]}]", {"field 'other_veins[0].lateral': required"});
  expectSpecError(pair + ", id: x}]", {"field 'other_veins[0].id': given more than once"});
  expectSpecError(pair + ", colour: blue}]", {"field 'other_veins[0].colour': unknown field"});
  expectSpecError("vein: {from: 0.2}", {"field 'vein.from': unknown field"});  // the target spans the arm
  expectSpecError(pair + ", id: vein}]", {"given more than once"});
  expectSpecError("other_veins: [{id: vein, depth: [0.014, 0.012, 0.018], lateral: [0.008, 0.022, 0.028]}]",
                  {"field 'other_veins[0].id': 'vein' names another vein already"});
  expectSpecError("other_veins: [{id: 'no spaces', depth: [0.014], lateral: [0.02]}]",
                  {"field 'other_veins[0].id': must be 1–32 letters, digits"});
  expectSpecError(pair + ", merge_into: ghost, merge_length: 0.1}]",
                  {"field 'other_veins[0].merge_into': must name another vein (paired, vein), got 'ghost'"});
  expectSpecError(pair + ", merge_length: 0.1}]", {"field 'other_veins[0].merge_length': is only meaningful"});
  expectSpecError(pair + ", from: 0.5, to: 0.52}]", {"field 'other_veins[0].to': must be at least 0.05 beyond"});
  expectSpecError(pair + ", merge_into: vein, merge_length: 0}]", {"field 'other_veins[0].merge_length': must be in (0,"});
  expectSpecError(pair + ", radius: 0.01}]", {"field 'other_veins[0].radius': must be in [0.0015, 0.005] m"});
  expectPhantomError("other_veins: [{id: p, depth: [0.014, 0.012, 0.018], lateral: [-0.010, 0.006, 0.012]}]",
                     {"field 'other_veins[0]': the vein comes within", "of vein's wall at t=0"});
  expectPhantomError("other_veins: [{id: p, depth: [0.018, 0.016, 0.022], lateral: [-0.002, 0.014, 0.02]}]",
                     {"field 'other_veins[0]': the vein comes within", "of the artery's wall"});
  expectSpecError("artery: {pulse: 0.4}", {"field 'artery.pulse': must be in [0, 0.15] of its radius"});
  expectSpecError("artery: {heart_rate_bpm: 300}", {"field 'artery.heart_rate_bpm': must be in [40, 180]"});
  expectSpecError("artery: {collapse_force: 5}", {"field 'artery.collapse_force': must be in [20, 1000] N"});
  expectSpecError("thrombi: [{from: 0.1, to: 0.2, compliance: 1.5}]", {"field 'thrombi[0].compliance': must be a fraction"});
  expectSpecError("thrombi: [{from: 0.1, to: 0.2, vein: cephalic}]",
                  {"field 'thrombi[0].vein': must name a vein (vein), got 'cephalic'"});
  expectSpecError(pair + ", from: 0.5}]\nthrombi: [{from: 0.1, to: 0.2, vein: paired}]",
                  {"field 'thrombi[0].vein': 'paired' runs over [0.5, 1] of the arm only"});
  expectSpecError("coupling_loss: [{from: 0.3}]", {"field 'coupling_loss[0].to': required"});
  expectSpecError("coupling_loss: [{from: 0.3, to: 0.4, lateral: [0.01, -0.01]}]",
                  {"field 'coupling_loss[0].lateral': must be [left edge, right edge]"});
  expectSpecError("coupling_loss: [{from: 0.3, to: 0.4, gap: 0.05}]", {"field 'coupling_loss[0].gap': must be in [0, 0.01] m"});
  expectSpecError("ultrasound: {depth: 0.06}",
                  {"field 'ultrasound.depth': must be one of the scanner's depth presets (0.04, 0.055, 0.07, 0.08 m)"});
  expectSpecError("ultrasound: {gain_db: 20}", {"field 'ultrasound.gain_db': must be in [-12, 12] dB"});
}

TEST(PhantomSpec, NoiseSeedChangesTheSensorNoiseNotThePatient) {
  const PhantomSpec spec = parsePhantomSpec("seed: 11\n", "a.yaml");
  const PhantomSpec repeat = parsePhantomSpec("seed: 11\nsensors: {noise_seed: 5}\n", "b.yaml");
  EXPECT_NE(robotSimNoise(spec).seed, robotSimNoise(repeat).seed);
  EXPECT_EQ(robotSimNoise(repeat).seed, 5u);
  const Phantom a(spec), b(repeat);
  for (double t : {0.1, 0.5, 0.9}) {
    EXPECT_EQ(a.veinCenter(t), b.veinCenter(t)) << "t=" << t;
  }
  EXPECT_EQ(parsePhantomSpec(toYaml(repeat), "round.yaml"), repeat);
}

TEST(PhantomSpec, ErrorsNameTheFieldAndWhatWasExpected) {
  expectSpecError("arm: {radius: [0.045, 0.040, 0.038]}",
                  {"test.yaml: field 'arm.radius': expected a list of 2 positive numbers, got 3 items"});
  expectSpecError("arm: {lenght: 0.3}",
                  {"test.yaml: field 'arm.lenght': unknown field (known: origin, yaw_deg, length, radius, flatten, "
                   "bumps, stiffness, damping)"});
  expectSpecError("colour: red", {"field 'colour': unknown field (known: name, seed, arm,"});
  expectSpecError("arm: {bumps: {count: 3, hight: 0.1}}", {"field 'arm.bumps.hight': unknown field"});
  expectSpecError("thrombi: [{from: 0.55, to: 0.40}]",
                  {"field 'thrombi[0].to': must be greater than 'from' (0.55)"});
  expectSpecError("thrombi: [{from: 0.1, to: 0.2}, {to: 0.5}]", {"field 'thrombi[1].from': required"});
  expectSpecError("thrombi: [{from: 0.1, to: 0.2, residual_open: 1.5}]",
                  {"field 'thrombi[0].residual_open': must be a fraction in [0, 1], got 1.5"});
  expectSpecError("thrombi: [{from: -0.1, to: 0.2}]", {"field 'thrombi[0].from': must be a fraction in [0, 1]"});
  expectSpecError("thrombi: {from: 0.1, to: 0.2}", {"field 'thrombi': expected a list of thrombi, got a mapping"});
  expectSpecError("vein: {depth: [0.014, 0.012, 0.018, 0.015]}",
                  {"field 'vein.depth': must have the same number of points as 'vein.lateral' (4 vs 3)"});
  expectSpecError("vein: {depth: []}", {"field 'vein.depth': expected a non-empty list of numbers"});
  expectSpecError("arm: {length: -0.3}", {"field 'arm.length': must be in [0.1, 0.6] m (a forearm to a whole upper limb), got -0.3"});
  expectSpecError("arm: {length: abc}", {"field 'arm.length': expected a number, got 'abc'"});
  expectSpecError("arm: {length: [1, 2]}", {"field 'arm.length': expected a number, got a list of 2 items"});
  expectSpecError("arm: {length: .inf}", {"field 'arm.length': expected a finite number"});
  expectSpecError("arm: {length: \"0.3\"}",
                  {"field 'arm.length': expected a number, got the text \"0.3\""});
  expectSpecError("seed: '7'", {"field 'seed': expected a non-negative integer, got the text \"7\""});
  expectSpecError("arm: {length: 0.3, length: 0.4}", {"field 'arm.length': given more than once"});
  expectSpecError("arm: {radius: [0.045, -0.01]}", {"field 'arm.radius[1]': must be in [0.015, 0.1] m", "got -0.01"});
  expectSpecError("arm: {radius: [0.045, x]}", {"field 'arm.radius[1]': expected a number, got 'x'"});
  expectSpecError("arm: {radius: 0.04}", {"field 'arm.radius': expected a list of 2 positive numbers, got '0.04'"});
  expectSpecError("arm: {origin: [0.5, 0.1]}", {"field 'arm.origin': expected a list of 3 numbers, got 2 items"});
  expectSpecError("arm: {flatten: 1.2}", {"field 'arm.flatten': must be in (0, 1]"});
  expectSpecError("arm: {flatten: 0}", {"field 'arm.flatten': must be in (0, 1]"});
  expectSpecError("arm: {stiffness: 0}", {"field 'arm.stiffness': must be in [100, 20000] N/m"});
  expectSpecError("arm: {damping: -1}", {"field 'arm.damping': must be in [0, 500] N·s/m"});
  expectSpecError("arm: {length: 0.1, radius: [0.1, 0.04]}", {"field 'arm.radius': taper", "too steep"});
  expectSpecError("arm: {bumps: {count: -1}}", {"field 'arm.bumps.count': must be in [0, 100000], got -1"});
  expectSpecError("arm: {bumps: {count: 2.5}}", {"field 'arm.bumps.count': expected an integer, got '2.5'"});
  expectSpecError("arm: {bumps: {width: 0}}", {"field 'arm.bumps.width': must be in [0.002, 0.1] m"});
  expectSpecError("arm: {bumps: {amplitude: -0.001}}", {"field 'arm.bumps.amplitude': must be in [0, 0.01] m"});
  expectSpecError("arm: [1, 2]", {"field 'arm': expected a mapping, got a list of 2 items"});
  expectSpecError("seed: -3", {"field 'seed': expected a non-negative integer, got '-3'"});
  expectSpecError("name: [a]", {"field 'name': expected a string"});
  expectSpecError("vein: {radius: 0}", {"field 'vein.radius': must be in [0.0015, 0.005] m"});
  expectSpecError("vein: {depth: [0.014, 0.002, 0.018]}",
                  {"field 'vein.depth[1]': must be deeper than 'vein.radius' (0.003), got 0.002"});
  expectSpecError("vein: {depth: [0.040, 0.012, 0.018]}",
                  {"field 'vein.depth[0]': must be shallower than the arm's vertical semi-axis at t=0 (0.03825)"});
  expectSpecError("vein: {depth: [0.014, 0.012, 0.030], lateral: [0.0, 0.0, 0.02]}",
                  {"field 'vein.depth[2]': puts the vein through the table"});
  expectSpecError("vein: {lateral: [-0.010, 0.006, 0.040]}",
                  {"field 'vein.lateral[2]': puts the vein outside the arm"});
  expectSpecError("vein: {collapse_force: 0}", {"field 'vein.collapse_force': must be in [0.5, 14] N"});
  expectSpecError("artery: {lateral_from_vein: 0.002, depth_from_vein: 0.001}",
                  {"field 'artery': the artery overlaps the vein"});
  expectSpecError("artery: {lateral_from_vein: 0.04}", {"field 'artery': puts the artery outside the arm"});
  expectSpecError("stickers: {start: 0.9, end: 0.1}", {"field 'stickers.end': must be greater than 'start' (0.9)"});
  expectSpecError("stickers: {start: 1.1}", {"field 'stickers.start': must be a fraction in [0, 1]"});
  expectSpecError("sensors: {ft_noise: 0.02}", {"field 'sensors.ft_noise': unknown field (known: noise_seed, depth_noise, ft,"});
  expectSpecError("sensors: {ft: {noise: {force: -0.1}}}", {"field 'sensors.ft.noise.force': must be in [0, 1] N"});
  expectSpecError("sensors: {ft: {drift: {torque: -1}}}", {"field 'sensors.ft.drift.torque': must be in [0, 0.01]"});
  expectSpecError("sensors: {ft: {bandwidth: 0}}", {"field 'sensors.ft.bandwidth': must be in [1, 500] Hz"});
  expectSpecError("sensors: {ft: {initial_bias: [0, 0, 0]}}",
                  {"field 'sensors.ft.initial_bias': expected a list of 6 numbers (N ×3, N·m ×3), got 3 items"});
  expectSpecError("sensors: {joint_torque: {estimate_bandwidth: -3}}",
                  {"field 'sensors.joint_torque.estimate_bandwidth': must be in [0.1, 500] Hz"});
  expectSpecError("sensors: {joint_torque: {nosie: 1}}", {"field 'sensors.joint_torque.nosie': unknown field"});
  expectSpecError("tissue: {growth: 300}", {"field 'tissue.growth': leaves no stiffness at zero indentation: "
                                            "arm.stiffness (1500 N/m) must exceed growth × 6 N = 1800 N/m"});
  expectSpecError("tissue: {growth: -1}", {"field 'tissue.growth': must be in [0, 300] 1/m"});
  expectSpecError("tissue: {relaxation: {fraction: 0.95}}", {"field 'tissue.relaxation.fraction': must be in [0, 0.9]"});
  expectSpecError("tissue: {relaxation: {time_constant: 0}}",
                  {"field 'tissue.relaxation.time_constant': must be in [0.01, 100] s"});
  expectSpecError("tissue: {variation: {along: 0.5, around: 0.4}}",
                  {"field 'tissue.variation': along + around must be at most 0.8"});
  expectSpecError("plant: {ideal: maybe}", {"field 'plant.ideal': expected true or false, got 'maybe'"});
  expectSpecError("plant: {friction: {coulomb: [1, 2]}}",
                  {"field 'plant.friction.coulomb': expected a list of 7 N·m, one per joint, got 2 items"});
  expectSpecError("plant: {friction: {velocity: [0.4, 0.2, 0.2, 0.4, 0.2, 0, 0.2]}}",
                  {"field 'plant.friction.velocity[5]': must be in [0.01, 2] rad/s", "got 0"});
  expectSpecError("plant: {rotor_inertia: [0.6, 0.6, 0.46, 0.46, 0.2, 0.2, 0.001]}",
                  {"field 'plant.rotor_inertia[6]': must be at least 0.01 kg·m²"});
  expectSpecError("plant: {payload_error: {mass: 0.5}}", {"field 'plant.payload_error.mass': must be within ±0.1 kg"});
  expectSpecError("plant: {payload_error: {com: [0, 0.1, 0]}}",
                  {"field 'plant.payload_error.com[1]': must be within ±0.05 m"});
  expectSpecError("plant: {stiction: 1}", {"field 'plant.stiction': unknown field (known: ideal, friction,"});
  expectSpecError("sensors: {hand_eye_error: {rotation_deg: -1}}",
                  {"field 'sensors.hand_eye_error.rotation_deg': must be in [0, 5] deg"});
  expectSpecError("arm: {length: 0.3, length: 0.4}", {"field 'arm.length': given more than once"});
  expectSpecError("- 1\n- 2\n", {"test.yaml: expected a mapping of phantom fields at the top level"});
  expectSpecError("arm: {radius: [0.045, 0.038}\n", {"test.yaml: invalid YAML at line 1"});
}

// Issue 20.16: values that passed validation and broke the simulation or the anatomy (a
// friction a million times Gaz et al.'s destabilised MuJoCo: "NaN, Inf or huge value in QACC").
TEST(PhantomSpec, EveryPhysicalFieldHasAPlausibleRange) {
  expectSpecError("plant: {friction: {coulomb: [0.273075, 0.43612, 0.32034, 0.6397, 0.41952, 151505, 0.282445]}}",
                  {"field 'plant.friction.coulomb[5]': must be in [0, 0.6] N·m (at most 5 % of the joint's 12 N·m "
                   "torque limit), got 151505"});
  expectSpecError("arm: {length: 34}", {"field 'arm.length': must be in [0.1, 0.6] m", "got 34"});
  expectSpecError("plant: {friction: {viscous: [0, 0, -0.5, 0, 0, 0, 0]}}",
                  {"field 'plant.friction.viscous[2]': must be in [0, 4.35] N·m·s/rad", "only takes energy out"});
  expectSpecError("arm: {stiffness: 0.0012}\ntissue: {growth: 0}",
                  {"field 'arm.stiffness': must be in [100, 20000] N/m (soft tissue under a probe face), got 0.0012"});
  expectSpecError("plant: {friction: {coulomb: [0.27, 0.44, 0.32, 0.64, 0.42, 0.6, 0.28], "
                  "velocity: [0.39, 0.22, 0.2, 0.36, 0.24, 0.01, 0.19]}}",
                  {"field 'plant.friction.coulomb[5]'", "friction slope of 60 N·m·s/rad at rest",
                   "1 ms simulation step would be unstable"});
  expectSpecError("arm: {origin: [0.5, -0.18, -1.0]}", {"field 'arm.origin[2]': must be in [-0.2, 0.5] m"});
  expectSpecError("arm: {origin: [0.84, 0.0, 0.0], yaw_deg: 0}",
                  {"field 'arm.origin': puts the arm's distal end 1.18 m from the robot base, beyond the Panda's reach"});
  expectSpecError("vein: {radius: 0.008}", {"field 'vein.radius': must be in [0.0015, 0.005] m (an upper-limb vein)"});
  expectSpecError("vein: {collapse_force: 40}", {"field 'vein.collapse_force': must be in [0.5, 14] N"});
  expectSpecError("artery: {radius: 0.02}", {"field 'artery.radius': must be in [0.001, 0.006] m"});
  expectSpecError("sensors: {ft: {initial_bias: [0, 0, 50, 0, 0, 0]}}",
                  {"field 'sensors.ft.initial_bias[2]': must be in [-20, 20] N"});
  expectSpecError("sensors: {ft: {bandwidth: 5000}}", {"field 'sensors.ft.bandwidth': must be in [1, 500] Hz"});
  expectSpecError("sensors: {depth_noise: 0.5}", {"field 'sensors.depth_noise': must be in [0, 0.01] m"});
  expectSpecError("sensors: {hand_eye_error: {translation: 0.3}}",
                  {"field 'sensors.hand_eye_error.translation': must be in [0, 0.02] m"});
  expectSpecError("tissue: {relaxation: {time_constant: 1e6}}",
                  {"field 'tissue.relaxation.time_constant': must be in [0.01, 100] s"});
  expectSpecError("plant: {rotor_inertia: [0.15, 0.15, 0.12, 0.12, 0.05, 0.05, 30]}",
                  {"field 'plant.rotor_inertia[6]': must be in [0.01, 1] kg·m²"});
  expectSpecError("plant: {friction: {offset: [0, 0, 0, 4, 0, 0, 0]}}",
                  {"field 'plant.friction.offset[3]': must be in [-0.5, 0.5] rad/s"});
  expectSpecError("arm: {bumps: {amplitude: 0.2}}", {"field 'arm.bumps.amplitude': must be in [0, 0.01] m"});
  EXPECT_NO_THROW(loadPhantomSpec(std::string(ROBDVT_SOURCE_DIR) + "/models/phantoms/default.yaml"));
  EXPECT_NO_THROW(loadPhantomSpec(std::string(ROBDVT_SOURCE_DIR) + "/models/phantoms/wrist-limit.yaml"));
}

TEST(PhantomSpec, FileErrorsNameTheFile) {
  auto loadMessage = [](const std::string& path) -> std::string {
    try {
      loadPhantomSpec(path);
    } catch (const PhantomSpecError& error) {
      return error.what();
    }
    return "<no error>";
  };
  EXPECT_EQ(loadMessage(kBadSpecDir + "bad_radius_count.yaml"),
            "bad_radius_count.yaml: field 'arm.radius': expected a list of 2 positive numbers, got 3 items");
  EXPECT_EQ(loadMessage(kBadSpecDir + "misspelled_field.yaml").rfind("misspelled_field.yaml: field 'arm.lenght': "
                                                                     "unknown field (known: origin, yaw_deg",
                                                                     0),
            0u);
  EXPECT_EQ(loadMessage(kBadSpecDir + "thrombus_reversed.yaml"),
            "thrombus_reversed.yaml: field 'thrombi[0].to': must be greater than 'from' (0.55), got 0.4");
  EXPECT_EQ(loadMessage(kBadSpecDir + "syntax_error.yaml").rfind("syntax_error.yaml: invalid YAML at line ", 0), 0u);
  const std::string missing = kBadSpecDir + "does_not_exist.yaml";
  EXPECT_EQ(loadMessage(missing), "cannot open phantom spec '" + missing + "'");
}

TEST(PhantomSpec, ConstructorValidatesProgrammaticSpecs) {
  PhantomSpec spec;
  spec.stickers.start = 0.95;
  EXPECT_THROW(Phantom{spec}, PhantomSpecError);
}

// ------------------------------------------------------------------ surface

TEST(Phantom, CrossSectionIsTheSpecEllipseWithoutBumps) {
  const Phantom phantom(specWithoutBumps());
  const Eigen::Vector3d a = phantom.axisDirection();
  const Eigen::Vector3d n = phantom.lateralDirection();
  EXPECT_NEAR(a.x(), 0.0, 1e-15);
  EXPECT_NEAR(a.y(), 1.0, 1e-15);
  EXPECT_NEAR(n.x(), -1.0, 1e-15);
  const Eigen::Vector3d origin(0.50, -0.18, 0.0);
  for (double t : {0.0, 0.3, 0.77, 1.0}) {
    const double r = 0.045 + (0.038 - 0.045) * t;
    EXPECT_NEAR(phantom.armRadius(t), r, 1e-15);
    for (double v : {0.0, 0.3, -0.5, 0.8}) {
      const Eigen::Vector3d p = origin + a * (0.34 * t) + n * (v * r);
      EXPECT_NEAR(phantom.surfaceHeight(p.x(), p.y()), 0.85 * r * std::sqrt(1.0 - v * v), 1e-12)
          << "t=" << t << " u/r=" << v;
      EXPECT_TRUE(phantom.onArm(p.x(), p.y()));
    }
    // The fillet lifts the skin above the ellipse near the table and ends within 0.25·f·r of it.
    const Eigen::Vector3d edge = origin + a * (0.34 * t) + n * (0.99 * r);
    EXPECT_GT(phantom.surfaceHeight(edge.x(), edge.y()), 0.85 * r * std::sqrt(1.0 - 0.99 * 0.99));
    const Eigen::Vector3d off = origin + a * (0.34 * t) + n * (1.0 + 0.25 * 0.85) * r;
    EXPECT_EQ(phantom.surfaceHeight(off.x(), off.y()), 0.0);
    EXPECT_FALSE(phantom.onArm(off.x(), off.y()));
  }
  // Rounded caps: the arm ends within half a radius (plus fillet) beyond each end.
  const Eigen::Vector3d tip0 = origin - a * (0.5 * 0.045 * 0.5);
  EXPECT_GT(phantom.surfaceHeight(tip0.x(), tip0.y()), 0.02);
  const Eigen::Vector3d past0 = origin - a * (0.5 * 0.046 * 1.25);
  EXPECT_EQ(phantom.surfaceHeight(past0.x(), past0.y()), 0.0);
  const Eigen::Vector3d past1 = origin + a * (0.34 + 0.5 * 0.038 * 1.25);
  EXPECT_EQ(phantom.surfaceHeight(past1.x(), past1.y()), 0.0);
  EXPECT_EQ(phantom.surfaceHeight(2.0, 2.0), 0.0);
}

TEST(Phantom, NormalIsTheFiniteDifferenceGradient) {
  const Phantom phantom{PhantomSpec{}};
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> x_dist(0.40, 0.60), y_dist(-0.23, 0.20);
  const double h = 1e-7;
  double worst = 0.0;
  Eigen::Vector2d worst_at = Eigen::Vector2d::Zero();
  int on_arm = 0;
  for (int i = 0; i < 20000; ++i) {
    const double x = x_dist(rng);
    const double y = y_dist(rng);
    const Eigen::Vector2d g = phantom.surfaceGradient(x, y);
    const Eigen::Vector2d fd((phantom.surfaceHeight(x + h, y) - phantom.surfaceHeight(x - h, y)) / (2 * h),
                             (phantom.surfaceHeight(x, y + h) - phantom.surfaceHeight(x, y - h)) / (2 * h));
    if ((g - fd).norm() > worst) {
      worst = (g - fd).norm();
      worst_at = Eigen::Vector2d(x, y);
    }
    const Eigen::Vector3d normal = phantom.surfaceNormal(x, y);
    ASSERT_NEAR(normal.norm(), 1.0, 1e-12);
    ASSERT_GT(normal.z(), 0.0);
    ASSERT_LT((normal - Eigen::Vector3d(-fd.x(), -fd.y(), 1.0).normalized()).norm(), 1e-5);
    on_arm += phantom.onArm(x, y) ? 1 : 0;
  }
  EXPECT_LT(worst, 1e-6) << "at " << worst_at.transpose() << " gradient "
                         << phantom.surfaceGradient(worst_at.x(), worst_at.y()).transpose();
  EXPECT_GT(on_arm, 5000);
}

// One-sided limits at every seam of the piecewise profile (ellipse | fillet at filletStart, fillet |
// table at footprintHalfWidth, body | cap at t = 0 and t = 1): the normals 2e-10 m apart must agree
// to 1e-6 rad. A C1 surface differs there by curvature × 2e-10 m × slope factor ≈ 1e-7 rad at most.
TEST(Phantom, NormalIsContinuousAcrossTheProfileSeams) {
  const Phantom phantom(specWithoutBumps());
  const Eigen::Vector3d origin(0.50, -0.18, 0.0);
  const Eigen::Vector3d a = phantom.axisDirection();
  const Eigen::Vector3d n = phantom.lateralDirection();
  auto expectSmooth = [&](const Eigen::Vector3d& seam, const Eigen::Vector3d& across) {
    const Eigen::Vector3d before = seam - across * 1e-10;
    const Eigen::Vector3d after = seam + across * 1e-10;
    const Eigen::Vector3d n0 = phantom.surfaceNormal(before.x(), before.y());
    const Eigen::Vector3d n1 = phantom.surfaceNormal(after.x(), after.y());
    EXPECT_LT((n1 - n0).norm(), 1e-6) << "seam at " << seam.transpose();
    EXPECT_NEAR(phantom.surfaceHeight(before.x(), before.y()), phantom.surfaceHeight(after.x(), after.y()), 1e-9);
  };
  for (double t : {0.0, 0.3, 1.0}) {
    const Eigen::Vector3d centre = origin + a * (0.34 * t);
    EXPECT_GT(phantom.filletStart(t), 0.8 * phantom.armRadius(t));
    EXPECT_LT(phantom.filletStart(t), phantom.armRadius(t));
    EXPECT_GT(phantom.footprintHalfWidth(t), phantom.armRadius(t));
    for (double side : {-1.0, 1.0}) {
      expectSmooth(centre + n * (side * phantom.filletStart(t)), n);
      expectSmooth(centre + n * (side * phantom.footprintHalfWidth(t)), n);
    }
  }
  for (double u : {0.0, 0.02, -0.035}) {
    expectSmooth(origin + n * u, a);
    expectSmooth(origin + a * 0.34 + n * u, a);
  }
}

// Walks straight lines across the fillets, the footprint edge and the cap joins. On a C1 surface the
// largest change of the normal (and of the height) between neighbouring samples shrinks in
// proportion to the step; at a kink (or a cliff) it stays at the kink's size however fine the step.
// So the jumps at a quarter of the step must be about a quarter (< 0.4) of those at the full step.
TEST(Phantom, SurfaceIsContinuouslyDifferentiable) {
  const Phantom phantom{PhantomSpec{}};
  const Eigen::Vector3d origin(0.50, -0.18, 0.0);
  const Eigen::Vector3d a = phantom.axisDirection();
  const Eigen::Vector3d n = phantom.lateralDirection();
  struct Jumps {
    double normal_angle = 0.0;  // rad
    double height = 0.0;        // m
  };
  auto walk = [&](const Eigen::Vector3d& from, const Eigen::Vector3d& to, double step) {
    const int count = static_cast<int>((to - from).norm() / step);
    Jumps jumps;
    Eigen::Vector3d previous_normal = phantom.surfaceNormal(from.x(), from.y());
    double previous_height = phantom.surfaceHeight(from.x(), from.y());
    for (int i = 1; i <= count; ++i) {
      const Eigen::Vector3d p = from + (to - from) * (static_cast<double>(i) / count);
      const Eigen::Vector3d normal = phantom.surfaceNormal(p.x(), p.y());
      const double height = phantom.surfaceHeight(p.x(), p.y());
      jumps.normal_angle = std::max(jumps.normal_angle, std::acos(std::min(1.0, normal.dot(previous_normal))));
      jumps.height = std::max(jumps.height, std::abs(height - previous_height));
      previous_normal = normal;
      previous_height = height;
    }
    return jumps;
  };
  auto check = [&](const Eigen::Vector3d& from, const Eigen::Vector3d& to) {
    const Jumps coarse = walk(from, to, 1e-5);
    const Jumps fine = walk(from, to, 2.5e-6);
    EXPECT_GT(coarse.normal_angle, 1e-4);  // the line does cross curved skin
    EXPECT_LT(fine.normal_angle, 0.4 * coarse.normal_angle) << "from " << from.transpose() << " to " << to.transpose();
    EXPECT_LT(fine.height, 0.4 * coarse.height) << "from " << from.transpose() << " to " << to.transpose();
    EXPECT_LT(coarse.normal_angle, 0.05);  // ≤ ~420 1/m (cap fillet) × 10 µm × slope factor
  };
  for (double t : {0.0, 0.1, 0.5, 0.95, 1.0}) {
    const Eigen::Vector3d centre = origin + a * (0.34 * t);
    check(centre - n * 0.07, centre + n * 0.07);  // across the arm, fillets and table
  }
  for (double u : {0.0, 0.01, -0.03, 0.04}) {
    check(origin - a * 0.05 + n * u, origin + a * 0.39 + n * u);  // along the arm, through both caps
  }
}

TEST(Phantom, BumpsAreSeededDeterministicAndOnTheUpperSurface) {
  const Phantom first{PhantomSpec{}};
  const Phantom again{PhantomSpec{}};
  PhantomSpec other_spec;
  other_spec.seed = 8;
  const Phantom other{other_spec};
  ASSERT_EQ(first.bumps().size(), 12u);
  ASSERT_EQ(other.bumps().size(), 12u);
  for (std::size_t i = 0; i < first.bumps().size(); ++i) {
    const PhantomBump& bump = first.bumps()[i];
    EXPECT_EQ(bump.center, again.bumps()[i].center);
    EXPECT_EQ(bump.amplitude, again.bumps()[i].amplitude);
    EXPECT_NE(bump.center, other.bumps()[i].center);
    EXPECT_GE(bump.amplitude, 0.5 * 0.003);
    EXPECT_LE(bump.amplitude, 0.003);
    EXPECT_EQ(bump.sigma, 0.02);
    const Eigen::Vector3d c(bump.center.x(), bump.center.y(), 0.0);
    const double t = first.tOfPoint(c);
    EXPECT_GE(t, 0.0);
    EXPECT_LE(t, 1.0);
    EXPECT_LE(std::abs(first.lateralOfPoint(c)), 0.5 * first.armRadius(t) + 1e-12);
  }
  // Golden values pin the random stream (mt19937_64 with hand-made uniforms), so a scene built on
  // another platform or standard library has the same bumps.
  EXPECT_NEAR(first.bumps()[0].center.x(), kGoldenBump0X, 1e-15);
  EXPECT_NEAR(first.bumps()[0].center.y(), kGoldenBump0Y, 1e-15);
  EXPECT_NEAR(first.bumps()[0].amplitude, kGoldenBump0Amplitude, 1e-18);

  const Phantom flat(specWithoutBumps());
  double largest_bump = 0.0;
  double largest_seed_difference = 0.0;
  for (double x = 0.44; x <= 0.56; x += 0.002) {
    for (double y = -0.20; y <= 0.18; y += 0.002) {
      EXPECT_EQ(first.surfaceHeight(x, y), again.surfaceHeight(x, y));
      const double bump = first.surfaceHeight(x, y) - flat.surfaceHeight(x, y);
      EXPECT_GE(bump, 0.0);
      if (!flat.onArm(x, y)) {
        EXPECT_EQ(bump, 0.0);
      }
      largest_bump = std::max(largest_bump, bump);
      largest_seed_difference =
          std::max(largest_seed_difference, std::abs(first.surfaceHeight(x, y) - other.surfaceHeight(x, y)));
    }
  }
  EXPECT_GT(largest_bump, 0.0015);
  EXPECT_LT(largest_bump, 12 * 0.003);
  EXPECT_GT(largest_seed_difference, 1e-3);
}

// ------------------------------------------------------------------ anatomy

TEST(Phantom, VeinFollowsTheControlPointsOffTheRidge) {
  const Phantom phantom{PhantomSpec{}};
  const std::vector<double> depth{0.014, 0.012, 0.018};
  const std::vector<double> lateral{-0.010, 0.006, 0.012};
  for (int k = 0; k < 3; ++k) {
    const double t = 0.5 * k;
    const Eigen::Vector3d centre = phantom.veinCenter(t);
    EXPECT_NEAR(phantom.surfaceHeight(centre.x(), centre.y()) - centre.z(), depth[k], 1e-12) << "t=" << t;
    EXPECT_NEAR(phantom.lateralOfPoint(centre), lateral[k], 1e-12) << "t=" << t;
    EXPECT_NEAR(phantom.tOfPoint(centre), t, 1e-12);
    EXPECT_DOUBLE_EQ(phantom.veinRadius(t), 0.003);
  }
  // Not under the ridge: the centre line is off the u = 0 line by ≥ 5 mm somewhere on both sides.
  double most_negative = 0.0;
  double most_positive = 0.0;
  for (int i = 0; i <= 100; ++i) {
    const double u = phantom.lateralOfPoint(phantom.veinCenter(i / 100.0));
    most_negative = std::min(most_negative, u);
    most_positive = std::max(most_positive, u);
  }
  EXPECT_LT(most_negative, -0.005);
  EXPECT_GT(most_positive, 0.005);
  // C1 centre line: the analytic tangent matches central differences.
  for (double t : {0.05, 0.25, 0.5, 0.5 + 1e-9, 0.8}) {
    const double h = 1e-6;
    const Eigen::Vector3d fd = (phantom.veinCenter(t + h) - phantom.veinCenter(t - h)).normalized();
    EXPECT_LT((phantom.veinTangent(t) - fd).norm(), 1e-6) << "t=" << t;
    const VesselFrame frame = phantom.veinFrame(t);
    EXPECT_NEAR(frame.tangent.dot(frame.lateral), 0.0, 1e-12);
    EXPECT_NEAR(frame.up.norm(), 1.0, 1e-12);
    EXPECT_GT(frame.up.z(), 0.9);
    EXPECT_GT(frame.lateral.dot(phantom.lateralDirection()), 0.9);
  }
}

TEST(Phantom, ArcLengthTableInvertsAndMatchesAPolyline) {
  const Phantom phantom{PhantomSpec{}};
  double polyline = 0.0;
  for (int i = 1; i <= 20000; ++i) polyline += (phantom.veinCenter(i / 20000.0) - phantom.veinCenter((i - 1) / 20000.0)).norm();
  EXPECT_NEAR(phantom.veinLength(), polyline, 1e-6);
  EXPECT_GT(phantom.veinLength(), 0.34);
  for (double t : {0.0, 0.123, 0.5, 0.9, 1.0}) {
    EXPECT_NEAR(phantom.veinTAtArcLength(phantom.veinArcLength(t)), t, 1e-9);
  }
}

TEST(Phantom, ArteryThrombiAndStickers) {
  const Phantom phantom{PhantomSpec{}};
  for (double t : {0.0, 0.4, 1.0}) {
    const Eigen::Vector3d offset = phantom.arteryCenter(t) - phantom.veinCenter(t);
    EXPECT_NEAR(offset.dot(phantom.lateralDirection()), 0.008, 1e-15);
    EXPECT_NEAR(offset.z(), -0.004, 1e-15);
  }
  EXPECT_DOUBLE_EQ(phantom.arteryRadius(), 0.0022);
  EXPECT_EQ(phantom.thrombusResidualOpen(0.54), 1.0);
  EXPECT_EQ(phantom.thrombusResidualOpen(0.55), 0.8);
  EXPECT_EQ(phantom.thrombusResidualOpen(0.62), 0.8);
  EXPECT_EQ(phantom.thrombusResidualOpen(0.71), 1.0);
  for (bool start : {true, false}) {
    const Eigen::Vector3d sticker = phantom.stickerCenter(start);
    EXPECT_NEAR(phantom.tOfPoint(sticker), start ? 0.08 : 0.92, 1e-12);
    EXPECT_NEAR(phantom.lateralOfPoint(sticker), 0.0, 1e-12);
    EXPECT_EQ(sticker.z(), phantom.surfaceHeight(sticker.x(), sticker.y()));
  }
  EXPECT_EQ(phantom.stickerRadius(), 0.006);
  const Eigen::Vector3d ridge = phantom.armAxisPoint(0.3);
  EXPECT_EQ(ridge.z(), phantom.surfaceHeight(ridge.x(), ridge.y()));
  EXPECT_NEAR(phantom.tOfPoint(ridge), 0.3, 1e-12);
}

TEST(Phantom, OraclePathIsOnTheSkinAboveTheVein) {
  const Phantom phantom{PhantomSpec{}};
  const OraclePath path = phantom.oraclePath(300);
  ASSERT_EQ(path.points.size(), 300u);
  ASSERT_EQ(path.axes.size(), 300u);
  ASSERT_EQ(path.s.size(), 300u);
  EXPECT_EQ(path.s.front(), 0.0);
  EXPECT_DOUBLE_EQ(path.s.back(), 1.0);
  EXPECT_DOUBLE_EQ(path.vein_t.front(), 0.08);
  EXPECT_DOUBLE_EQ(path.vein_t.back(), 0.92);
  double worst_axis_distance = 0.0;
  double largest_tilt = 0.0;
  for (std::size_t i = 0; i < path.points.size(); ++i) {
    const Eigen::Vector3d& p = path.points[i];
    const Eigen::Vector3d& axis = path.axes[i];
    EXPECT_NEAR(p.z(), phantom.surfaceHeight(p.x(), p.y()), 1e-15);
    EXPECT_NEAR(axis.norm(), 1.0, 1e-12);
    EXPECT_LT((axis + phantom.surfaceNormal(p.x(), p.y())).norm(), 1e-15);
    const Eigen::Vector3d vein = phantom.veinCenter(path.vein_t[i]);
    const Eigen::Vector3d offset = vein - p;
    EXPECT_GT(offset.dot(axis), 0.011);  // the vein is ahead of the probe, inside the arm
    worst_axis_distance = std::max(worst_axis_distance, (offset - offset.dot(axis) * axis).norm());
    largest_tilt = std::max(largest_tilt, std::acos(std::min(1.0, -axis.z())));
    if (i > 0) {
      EXPECT_GT(path.s[i], path.s[i - 1]);
    }
  }
  EXPECT_LT(worst_axis_distance, 1e-4);  // brief: within 0.1 mm; the solve reaches ~1e-12 m
  EXPECT_LT(worst_axis_distance, 1e-9);
  EXPECT_NEAR(path.max_residual, worst_axis_distance, 1e-15);
  // The vein is off the ridge, so the probe must tilt (a vertical-projection path would be wrong).
  EXPECT_GT(largest_tilt, 0.1);
  EXPECT_THROW(phantom.oraclePath(1), std::invalid_argument);
}

// ------------------------------------------------------------------ MuJoCo heightfield

class TempDir {
 public:
  TempDir() : path_(std::filesystem::temp_directory_path() / ("robdvt_test_phantom_" + std::to_string(::getpid()))) {
    std::filesystem::create_directories(path_);
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct DataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
using ModelPtr = std::unique_ptr<mjModel, ModelDeleter>;
using DataPtr = std::unique_ptr<mjData, DataDeleter>;

ModelPtr loadModel(const TempDir& dir, const std::string& xml) {
  const std::string path = dir.file("scene.xml");
  std::ofstream(path) << xml;
  char error[1000] = "";
  ModelPtr model(mj_loadXML(path.c_str(), nullptr, error, sizeof(error)));
  EXPECT_NE(model, nullptr) << error;
  return model;
}

std::string hfieldXml(const HeightfieldGrid& grid, const std::string& file_attribute) {
  std::ostringstream xml;
  xml.precision(17);
  xml << "<mujoco><asset><hfield name='terrain' " << file_attribute << " size='" << grid.size[0] << " "
      << grid.size[1] << " " << grid.size[2] << " " << grid.size[3] << "'/></asset>"
      << "<worldbody><geom name='phantom' type='hfield' hfield='terrain' pos='" << grid.center.x() << " "
      << grid.center.y() << " " << grid.base_z << "'/></worldbody></mujoco>";
  return xml.str();
}

// z of the first hit of a vertical ray down onto geom 0, or NaN on a miss.
double rayHeight(const mjModel* m, const mjData* d, double x, double y, double z_from) {
  const mjtNum point[3] = {x, y, z_from};
  const mjtNum down[3] = {0.0, 0.0, -1.0};
  int geom = -1;
  const mjtNum distance = mj_ray(m, d, point, down, nullptr, 1, -1, &geom);
  return geom == 0 ? z_from - distance : std::nan("");
}

TEST(PhantomHeightfield, MujocoLayoutRowsAlongYColumnsAlongX) {
  // A 3×4 grid, one raised node at a time: the ray finds it exactly where HeightfieldGrid says.
  HeightfieldGrid grid;
  grid.center = Eigen::Vector2d(1.0, 2.0);
  grid.base_z = 0.5;
  grid.nrow = 3;
  grid.ncol = 4;
  grid.cell_size = 0.2;
  grid.size = {0.3, 0.2, 0.1, 0.05};
  const TempDir dir;
  const ModelPtr model = loadModel(dir, hfieldXml(grid, "nrow='3' ncol='4'"));
  ASSERT_NE(model, nullptr);
  ASSERT_EQ(model->hfield_nrow[0], 3);
  ASSERT_EQ(model->hfield_ncol[0], 4);
  const DataPtr data(mj_makeData(model.get()));
  mj_forward(model.get(), data.get());
  for (int raised = 0; raised < 12; ++raised) {
    std::fill(model->hfield_data, model->hfield_data + 12, 0.0f);
    model->hfield_data[raised] = 1.0f;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) {
        // Nodes on the border are nudged 1 nm inwards (a ray exactly on the outer edge misses); the
        // steepest facet has slope 0.5, so the nudge changes the height by ≤ 5e-10 m.
        const double x = grid.center.x() - grid.size[0] + c * grid.cell_size + (c == 0 ? 1e-9 : c == 3 ? -1e-9 : 0.0);
        const double y = grid.center.y() - grid.size[1] + r * grid.cell_size + (r == 0 ? 1e-9 : r == 2 ? -1e-9 : 0.0);
        const double expected = grid.base_z + (r * 4 + c == raised ? grid.size[2] : 0.0);
        EXPECT_NEAR(rayHeight(model.get(), data.get(), x, y, 2.0), expected, 1e-8)
            << "raised " << raised << " node r=" << r << " c=" << c;
      }
    }
  }
}

double maxRayError(const Phantom& phantom, const mjModel* m, const mjData* d, int* samples) {
  // Points on the arm's top: t over the body, |u| ≤ 0.7 r (slopes up to ~45°).
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> t_dist(0.0, 1.0), v_dist(-0.7, 0.7);
  const Eigen::Vector3d origin(phantom.spec().arm.origin[0], phantom.spec().arm.origin[1], phantom.spec().arm.origin[2]);
  double worst = 0.0;
  *samples = 0;
  for (int i = 0; i < 5000; ++i) {
    const double t = t_dist(rng);
    const Eigen::Vector3d p = origin + phantom.axisDirection() * (t * phantom.spec().arm.length) +
                              phantom.lateralDirection() * (v_dist(rng) * phantom.armRadius(t));
    const double ray = rayHeight(m, d, p.x(), p.y(), origin.z() + 0.3);
    if (std::isnan(ray)) {
      ADD_FAILURE() << "ray missed the hfield at " << p.transpose();
      continue;
    }
    worst = std::max(worst, std::abs(ray - phantom.surfaceHeight(p.x(), p.y())));
    ++*samples;
  }
  return worst;
}

TEST(PhantomHeightfield, RayOnOneMillimetreGridMatchesTheAnalyticSurface) {
  const Phantom phantom{PhantomSpec{}};
  const HeightfieldGrid grid = phantom.heightfield(0.001);
  ASSERT_EQ(grid.data.size(), static_cast<std::size_t>(grid.nrow) * grid.ncol);
  EXPECT_NEAR(grid.size[0], 0.5 * (grid.ncol - 1) * 0.001, 1e-15);
  EXPECT_NEAR(grid.size[1], 0.5 * (grid.nrow - 1) * 0.001, 1e-15);
  EXPECT_EQ(*std::max_element(grid.data.begin(), grid.data.end()), 1.0f);
  EXPECT_EQ(*std::min_element(grid.data.begin(), grid.data.end()), 0.0f);
  // Coverage: every node within 5 cm of the arm's footprint is inside the grid, i.e. every node
  // closer than 5 cm to the grid's border is table.
  for (int r = 0; r < grid.nrow; ++r) {
    for (int c = 0; c < grid.ncol; ++c) {
      const double x = grid.center.x() - grid.size[0] + c * grid.cell_size;
      const double y = grid.center.y() - grid.size[1] + r * grid.cell_size;
      const double border = std::min({x - (grid.center.x() - grid.size[0]), (grid.center.x() + grid.size[0]) - x,
                                       y - (grid.center.y() - grid.size[1]), (grid.center.y() + grid.size[1]) - y});
      if (border < 0.0499) {
        ASSERT_FALSE(phantom.onArm(x, y)) << "arm within 5 cm of the border at " << x << ", " << y;
      }
    }
  }

  const TempDir dir;
  const ModelPtr model = loadModel(dir, hfieldXml(grid, "nrow='" + std::to_string(grid.nrow) + "' ncol='" +
                                                         std::to_string(grid.ncol) + "'"));
  ASSERT_NE(model, nullptr);
  std::copy(grid.data.begin(), grid.data.end(), model->hfield_data);
  const DataPtr data(mj_makeData(model.get()));
  mj_forward(model.get(), data.get());
  int samples = 0;
  const double worst = maxRayError(phantom, model.get(), data.get(), &samples);
  EXPECT_EQ(samples, 5000);
  EXPECT_LT(worst, 1e-4);
  std::printf("[ measured ] mj_ray vs surfaceHeight on a 1 mm grid: max |error| = %.3g m over %d points\n", worst,
              samples);
}

TEST(PhantomHeightfield, BinaryFileLoadsWithTheSameLayout) {
  PhantomSpec spec;
  spec.arm.yaw_deg = 30.0;  // not axis-aligned, so a transposed or flipped grid would show
  const Phantom phantom{spec};
  const HeightfieldGrid grid = phantom.heightfield(0.002);
  const TempDir dir;
  writeHeightfieldFile(grid, dir.file("terrain.bin"));
  const ModelPtr model = loadModel(dir, hfieldXml(grid, "file='" + dir.file("terrain.bin") + "'"));
  ASSERT_NE(model, nullptr);
  ASSERT_EQ(model->hfield_nrow[0], grid.nrow);
  ASSERT_EQ(model->hfield_ncol[0], grid.ncol);
  double worst_data = 0.0;
  for (std::size_t i = 0; i < grid.data.size(); ++i) {
    worst_data = std::max(worst_data, std::abs(static_cast<double>(model->hfield_data[i]) - grid.data[i]));
  }
  EXPECT_LT(worst_data, 1e-6);
  const DataPtr data(mj_makeData(model.get()));
  mj_forward(model.get(), data.get());
  int samples = 0;
  EXPECT_LT(maxRayError(phantom, model.get(), data.get(), &samples), 2e-4);  // 2 mm cells
}

TEST(PhantomHeightfield, RejectsBadCellSizes) {
  const Phantom phantom{PhantomSpec{}};
  EXPECT_THROW(phantom.heightfield(0.0), std::invalid_argument);
  EXPECT_THROW(phantom.heightfield(-0.001), std::invalid_argument);
  EXPECT_THROW(phantom.heightfield(1e-6), std::invalid_argument);
}

}  // namespace
}  // namespace robdvt
