#include "robdvt/loop/controller_config.h"

#include <algorithm>
#include <array>
#include <sstream>
#include <string>

#include "robdvt/core/yaml_fields.h"

namespace robdvt {
namespace {

constexpr double kDampingRatio = 0.8;  // paper Sec. III-A
// Least Cartesian stiffness of the probe frame that holds the probe on its reference: weaker
// springs let the arm's unmodelled friction (~1–2 N at the probe) move it centimetres off.
constexpr double kMinTranslationalStiffness = 100.0;  // N/m
constexpr double kMinRotationalStiffness = 5.0;       // N·m/rad
// The safety box stays inside the Panda's reach (0.855 m) and above the table the robot stands on
// (z = 0 in B), which it may undercut by kWorkspaceBelowTable (a probe pressed into a thin arm).
constexpr double kWorkspaceReach = 0.9;       // m, |x|, |y|
constexpr double kWorkspaceBelowTable = 0.05; // m
constexpr double kWorkspaceTop = 1.2;         // m

// A Cartesian stiffness (N/m ×3, N·m/rad ×3), each axis at least the least that holds a probe.
Vector6d cartesianStiffness(YamlFields& fields, const std::string& key, const Vector6d& fallback,
                            double max) {
  const Vector6d stiffness = fields.numbers(key, fallback, 0.0, max);
  for (int axis = 0; axis < 6; ++axis) {
    const bool linear = axis < 3;
    const double least = linear ? kMinTranslationalStiffness : kMinRotationalStiffness;
    if (stiffness[axis] < least) {
      std::ostringstream problem;
      problem << "item " << axis << " is " << stiffness[axis] << (linear ? " N/m" : " N·m/rad")
              << ": a probe held by a spring under " << least << (linear ? " N/m" : " N·m/rad")
              << " is pushed off its reference by the arm's own friction";
      fields.fail(key, problem.str());
    }
  }
  return stiffness;
}

Eigen::Vector3d workspaceCorner(YamlFields& fields, const std::string& key, const Eigen::Vector3d& fallback) {
  const Eigen::Vector3d corner = fields.numbers(key, fallback, -2.0, 2.0);
  const double lo[3] = {-kWorkspaceReach, -kWorkspaceReach, -kWorkspaceBelowTable};
  const double hi[3] = {kWorkspaceReach, kWorkspaceReach, kWorkspaceTop};
  const char* axis_name[3] = {"x", "y", "z"};
  for (int axis = 0; axis < 3; ++axis) {
    if (corner[axis] < lo[axis] || corner[axis] > hi[axis]) {
      std::ostringstream problem;
      problem << axis_name[axis] << " = " << corner[axis] << " m is outside [" << lo[axis] << ", " << hi[axis]
              << "] m: the workspace must lie within the Panda's reach and at most " << kWorkspaceBelowTable
              << " m below the table (z = 0)";
      fields.fail(key, problem.str());
    }
  }
  return corner;
}

// The enumerator of `choices` named by field `key` (default `fallback`); an error listing the
// names otherwise.
template <typename Enum, std::size_t N>
Enum namedChoice(YamlFields& fields, const std::string& key, Enum fallback,
                 const std::array<Enum, N>& choices, const char* (*name)(Enum)) {
  const std::string text = fields.text(key, name(fallback));
  const auto found = std::find_if(choices.begin(), choices.end(),
                                  [&](Enum choice) { return text == name(choice); });
  if (found == choices.end()) {
    std::string expected;
    for (std::size_t k = 0; k < N; ++k) expected += (k == 0 ? "" : k + 1 == N ? " or " : ", ") + std::string(name(choices[k]));
    fields.fail(key, "must be " + expected);
  }
  return *found;
}

ControllerConfig readConfig(const YAML::Node& root, const std::string& source) {
  ControllerConfig config;
  YamlFields fields(root, source, "");
  config.tau_rate_max = fields.number("tau_rate_max", 1000.0, 1.0, 1000.0);

  YamlFields hold = fields.child("hold");
  Vector7d hold_stiffness;
  hold_stiffness << 600, 600, 600, 600, 250, 150, 50;
  Vector7d hold_damping;
  hold_damping << 50, 50, 50, 20, 20, 20, 10;
  config.hold.stiffness = hold.numbers("stiffness", hold_stiffness, 0.0, 5000.0);
  config.hold.damping = hold.numbers("damping", hold_damping, 0.0, 500.0);
  hold.rejectUnknown();

  YamlFields move = fields.child("move");
  Vector6d move_stiffness;
  move_stiffness << 1200, 1200, 1200, 90, 90, 90;
  config.move.stiffness = cartesianStiffness(move, "stiffness", move_stiffness, 5000.0);
  const double damping_ratio = move.number("damping_ratio", kDampingRatio, 0.1, 2.0);
  config.move.damping = criticalDamping(Vector6d(config.move.stiffness), damping_ratio);
  const double nullspace_stiffness = move.number("nullspace_stiffness", 10.0, 0.0, 200.0);
  config.move.nullspace_stiffness = Vector7d::Constant(nullspace_stiffness);
  config.move.nullspace_damping =
      Vector7d::Constant(move.number("nullspace_damping", 10.0, 0.0, 100.0));
  config.move_limits.max_linear_speed = move.number("max_linear_speed", 0.10, 0.001, 0.25);
  config.move_limits.max_angular_speed = move.number("max_angular_speed", 0.5, 0.01, 2.0);
  config.move_limits.min_duration = move.number("min_duration", 0.5, 0.0, 10.0);
  config.move_limits.max_linear_acceleration =
      move.number("max_linear_acceleration", 0.1, 0.001, 10.0);
  config.move_limits.max_angular_acceleration =
      move.number("max_angular_acceleration", 0.5, 0.001, 50.0);
  config.move_limits.max_posture_joint_speed = move.number("max_posture_joint_speed", 0.25, 0.01, 1.0);
  move.rejectUnknown();

  YamlFields limits = fields.child("joint_limits");
  Vector7d avoidance_stiffness;
  avoidance_stiffness << 40, 40, 40, 40, 10, 10, 10;
  config.limit_avoidance.zone = limits.number("avoidance_zone", 0.2, 0.01, 1.0);
  config.limit_avoidance.stiffness =
      limits.numbers("avoidance_stiffness", avoidance_stiffness, 0.0, 500.0);
  limits.rejectUnknown();

  YamlFields contact = fields.child("contact");
  const Vector6d contact_stiffness = cartesianStiffness(contact, "stiffness", move_stiffness, 5000.0);
  config.contact.stiffness = contact_stiffness;
  config.contact.damping = criticalDamping(
      contact_stiffness, contact.number("damping_ratio", kDampingRatio, 0.1, 2.0));
  const double contact_nullspace = contact.number("nullspace_stiffness", 5.0, 0.0, 200.0);
  config.contact.nullspace_stiffness = Vector7d::Constant(contact_nullspace);
  config.contact.nullspace_damping = criticalDamping(
      Vector7d(config.contact.nullspace_stiffness), kDampingRatio);
  config.approach_speed = contact.number("approach_speed", 0.015, 0.001, 0.05);
  config.landing_law =
      namedChoice(contact, "landing_law", config.landing_law, kLandingLaws, landingLawName);
  config.tracking_law =
      namedChoice(contact, "tracking_law", config.tracking_law, kTrackingLaws, trackingLawName);
  StiffnessEstimatorParams& stiffness = config.stiffness_estimate;
  stiffness.prior = contact.number("tissue_stiffness_prior", stiffness.prior, 100.0, 20000.0);
  stiffness.memory_depth =
      contact.number("stiffness_memory_depth", stiffness.memory_depth, 0.0002, 0.05);
  config.settle_error = contact.number("settle_error", 0.3, 0.01, 5.0);
  config.settle_time = contact.number("settle_time", 0.5, 0.0, 10.0);
  contact.rejectUnknown();

  YamlFields approach = fields.child("approach");
  ApproachParams& a = config.approach;
  a.engage_lateral = approach.number("engage_lateral", 0.005, 0.0005, 0.05);
  a.engage_orientation = approach.number("engage_orientation", 0.0873, 0.001, 0.5);
  a.hover_height = approach.number("hover_height", 0.01, 0.002, 0.1);
  a.lift_acceleration = approach.number("lift_acceleration", 1.0, 0.05, 5.0);
  a.offset_speed = approach.number("offset_speed", 0.005, 0.0005, 0.05);
  a.offset_angular_speed = approach.number("offset_angular_speed", 0.0873, 0.005, 1.0);
  a.max_force_rate = approach.number("max_force_rate", 5.0, 0.1, 100.0);
  approach.rejectUnknown();

  YamlFields reach = fields.child("reachability");
  ReachabilityParams& r = config.reachability;
  r.samples = static_cast<int>(reach.number("samples", 41, 2, kPathPlanMaxSamples));
  r.contact_depth = reach.number("contact_depth", 0.01, 0.0, 0.05);
  r.margin = reach.number("margin", 0.15, 0.0, 1.0);
  r.min_manipulability = reach.number("min_manipulability", 0.005, 0.0, 1.0);
  r.max_joint_speed_fraction = reach.number("max_joint_speed_fraction", 0.25, 0.01, 1.0);
  r.full_speed_manipulability = reach.number("full_speed_manipulability", 0.015, 0.0, 1.0);
  r.min_scan_speed = reach.number("min_scan_speed", 0.002, 0.0001, 0.1);
  r.max_scan_angular_speed = reach.number("max_scan_angular_speed", 0.25, 0.01, 5.0);
  r.scan_acceleration = reach.number("scan_acceleration", 0.05, 0.001, 10.0);
  r.transit_margin = reach.number("transit_margin", 0.06, 0.0, 1.0);
  if (r.transit_margin > r.margin) reach.fail("transit_margin", "must not exceed margin");
  r.hover_height = a.hover_height;
  reach.rejectUnknown();

  YamlFields force = fields.child("force_law");
  config.force_law.k_c = force.number("k_c", 0.4, 0.01, 10.0);
  config.force_law.k_s = force.number("k_s", 0.99, 0.5, 0.999);
  config.force_law.k_mf = force.number("k_mf", 0.008, 0.0, 0.1);
  config.force_law.k_f = force.number("k_f", 0.0065, 0.0, 0.1);
  config.force_law.constrained_clip = force.number("constrained_clip", 0.38, 0.01, 10.0);
  if (config.force_law.constrained_clip >= config.force_law.k_c) {
    force.fail("constrained_clip", "must be below k_c (the log barrier is infinite at k_c)");
  }
  config.force_law.constrained_gain = force.number("constrained_gain", 0.00385, 0.0, 0.1);
  config.force_law.fundamental_gain = force.number("fundamental_gain", 0.005, 0.0, 0.1);
  config.contact_filter.f_low = force.number("f_low", 1.0, 0.0, 10.0);
  config.contact_filter.f_high = force.number("f_high", 2.0, 0.01, 20.0);
  if (config.contact_filter.f_high <= config.contact_filter.f_low) {
    force.fail("f_high", "must be greater than f_low");
  }
  config.contact_filter.k_alpha = force.number("k_alpha", 10.0, 0.1, 1000.0);
  config.stiffness_estimate.f_low = config.contact_filter.f_low;
  config.impedance_axis_stiffness = force.number("impedance_axis_stiffness", 100.0, 1.0, 5000.0);
  config.impedance_offset = force.number("impedance_offset", 0.006, 0.0, 0.05);
  force.rejectUnknown();

  YamlFields payload = fields.child("payload");
  config.payload.mass = payload.number("mass", 0.32, 0.0, 5.0);
  config.payload.com_S = payload.numbers("com", Eigen::Vector3d(0.0, 0.014313, 0.057219), -0.5, 0.5);
  payload.rejectUnknown();

  YamlFields tare = fields.child("tare");
  config.tare.settle_time = tare.number("settle_time", 0.2, 0.0, 5.0);
  config.tare.window = tare.number("window", 0.5, 0.01, 10.0);
  config.tare.contact_bandwidth = tare.number("contact_bandwidth", 3.0, 0.1, 1000.0);
  tare.rejectUnknown();

  YamlFields safety = fields.child("safety");
  SafetyParams& s = config.safety;
  s.max_contact_force = safety.number("max_contact_force", 15.0, 1.0, 50.0);
  s.max_scan_speed = safety.number("max_scan_speed", 0.030, 0.001, 0.1);
  s.max_contact_probe_speed = safety.number("max_contact_probe_speed", 0.05, 0.005, 0.2);
  s.max_free_probe_speed = safety.number("max_free_probe_speed", 0.125, 0.01, 0.5);
  if (s.max_free_probe_speed <= config.move_limits.max_linear_speed) {
    safety.fail("max_free_probe_speed", "must be above move.max_linear_speed");
  }
  if (s.max_contact_probe_speed <= s.max_scan_speed) {
    safety.fail("max_contact_probe_speed", "must be above max_scan_speed");
  }
  s.workspace.min = workspaceCorner(safety, "workspace_min", Eigen::Vector3d(0.30, -0.25, 0.0));
  s.workspace.max = workspaceCorner(safety, "workspace_max", Eigen::Vector3d(0.70, 0.25, 0.30));
  if ((s.workspace.max - s.workspace.min).minCoeff() <= 0.0) {
    safety.fail("workspace_max", "must be above workspace_min on every axis");
  }
  s.retract_distance = safety.number("retract_distance", 0.05, 0.005, 0.3);
  s.commander_timeout = safety.number("commander_timeout", 0.5, 0.01, 60.0);
  s.joint_limit_margin = safety.number("joint_limit_margin", 0.03, 0.0, 0.5);
  if (s.joint_limit_margin >= config.reachability.transit_margin) {
    safety.fail("joint_limit_margin", "must be below reachability.transit_margin (and margin)");
  }
  s.tracking_position = safety.number("tracking_position", 0.005, 0.0005, 0.1);
  s.tracking_orientation = safety.number("tracking_orientation", 0.0873, 0.005, 1.0);
  s.land_timeout = safety.number("land_timeout", 10.0, 0.5, 120.0);
  s.land_max_travel = safety.number("land_max_travel", 0.04, 0.005, 0.2);
  if (s.land_max_travel <= config.approach.hover_height) {
    safety.fail("land_max_travel", "must be above approach.hover_height");
  }
  s.arrival_position = safety.number("arrival_position", 0.001, 0.0001, 0.02);
  s.arrival_orientation = safety.number("arrival_orientation", 0.0175, 0.001, 0.2);
  s.arrival_timeout = safety.number("arrival_timeout", 2.0, 0.1, 30.0);
  safety.rejectUnknown();
  config.reachability.max_scan_speed = s.max_scan_speed;

  YamlFields fixture = fields.child("virtual_fixture");
  InteractParams& i = config.interact;
  VirtualFixtureParams& vf = i.fixture;
  vf.interaction_bandwidth = fixture.number("interaction_bandwidth", 5.0, 0.1, 500.0);
  vf.path_dead_zone = fixture.number("path_dead_zone", 1.0, 0.0, 10.0);
  vf.path_force_limit = fixture.number("path_force_limit", 4.5, 0.1, 20.0);
  if (vf.path_force_limit <= vf.path_dead_zone) {
    fixture.fail("path_force_limit", "must be above path_dead_zone (else the hand never moves s)");
  }
  vf.path_gain = fixture.number("path_gain", 0.07, 0.0, 1.0);
  vf.max_path_speed = fixture.number("max_path_speed", 0.02, 0.0, s.max_scan_speed);
  vf.max_path_acceleration = fixture.number("max_path_acceleration", 0.1, 0.001, 10.0);
  vf.force_dead_zone = fixture.number("force_dead_zone", 1.5, 0.0, 10.0);
  vf.force_force_limit = fixture.number("force_force_limit", 4.0, 0.1, 20.0);
  if (vf.force_force_limit <= vf.force_dead_zone) {
    fixture.fail("force_force_limit", "must be above force_dead_zone (else the hand never changes f_d)");
  }
  vf.force_gain = fixture.number("force_gain", 2.0, 0.0, 100.0);
  if (vf.force_gain * (vf.force_force_limit - vf.force_dead_zone) > config.approach.max_force_rate) {
    fixture.fail("force_gain", "force_gain·(force_force_limit − force_dead_zone) must not exceed "
                               "approach.max_force_rate (the contact controller's f_d ramp)");
  }
  // Below contact_filter.f_high the contact filter (Eq. 4) keeps α < 1 and the force limit-cycles
  // (LAND and SWEEP refuse such an f_d for the same reason).
  vf.f_min = fixture.number("f_min", 2.0, config.contact_filter.f_high, s.max_contact_force);
  vf.f_max = fixture.number("f_max", 12.0, vf.f_min, s.max_contact_force);
  if (vf.f_max >= s.max_contact_force) {
    fixture.fail("f_max", "must be below safety.max_contact_force (a desired force at the ceiling "
                          "retracts at its first overshoot)");
  }
  vf.detent_width = fixture.number("detent_width", 0.003, 0.0, 0.05);
  vf.detent_speed = fixture.number("detent_speed", 0.005, 0.0, vf.max_path_speed);
  vf.detent_time = fixture.number("detent_time", 0.1, 0.01, 10.0);
  Vector6d fixture_stiffness;
  fixture_stiffness << 15000, 15000, 1200, 150, 150, 150;
  i.gains.stiffness = cartesianStiffness(fixture, "stiffness", fixture_stiffness, 30000.0);
  i.gains.damping = criticalDamping(Vector6d(i.gains.stiffness),
                                    fixture.number("damping_ratio", kDampingRatio, 0.1, 2.0));
  i.gains.nullspace_stiffness = config.contact.nullspace_stiffness;
  i.gains.nullspace_damping = config.contact.nullspace_damping;
  i.stiffness_ramp = fixture.number("stiffness_ramp", 0.5, 0.0, 10.0);
  i.pedal_timeout = fixture.number("pedal_timeout", 0.3, 0.05, 10.0);
  fixture.rejectUnknown();

  YamlFields lockstep = fields.child("lockstep");
  LockstepParams& l = config.lockstep;
  constexpr double kTwoTicks = 0.002;  // s: a lag below two control periods would stall the loop
  constexpr double kUsFramePeriod = 1.0 / 30.0;  // s, the sensor thread's default frame period
  l.commander_lag = lockstep.number("commander_lag", 0.020, kTwoTicks, s.commander_timeout / 2);
  l.segmenter_lag = lockstep.number("segmenter_lag", 0.025, kTwoTicks, kUsFramePeriod);
  l.participant_timeout = lockstep.number("participant_timeout", 5.0, 0.1, 60.0);
  lockstep.rejectUnknown();

  fields.rejectUnknown();
  return config;
}

}  // namespace

ControllerConfig defaultControllerConfig() { return readConfig(YAML::Node(), "defaults"); }

ControllerConfig loadControllerConfig(const std::string& path) {
  return readConfig(loadYamlFile(path), path);
}

}  // namespace robdvt
