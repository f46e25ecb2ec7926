#include "robdvt/sim/patient_motion.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include <Eigen/Geometry>
#include <yaml-cpp/yaml.h>

#include "robdvt/core/yaml_fields.h"
#include "robdvt/sim/phantom.h"

namespace robdvt {
namespace {

constexpr double kDegree = M_PI / 180.0;
constexpr double kMaxTime = 1e9;          // s
constexpr double kMaxTranslation = 0.1;   // m
constexpr double kMaxRotationDeg = 45.0;
constexpr double kMaxVelocity = 0.05;     // m/s
constexpr double kMaxAngularDegS = 10.0;  // °/s
constexpr double kMaxFrequency = 5.0;     // Hz
constexpr double kMinStepDuration = 0.01; // s
constexpr double kMaxForce = 100.0;       // N

// Per kind (MotionKind order): its key and the keys and limits of its translation and rotation.
struct KindKeys {
  const char* name;
  const char* translation;
  double translation_limit;
  const char* rotation;
  double rotation_limit_deg;
};
constexpr KindKeys kKinds[] = {
    {"step", "translate", kMaxTranslation, "rotate_deg", kMaxRotationDeg},
    {"drift", "velocity", kMaxVelocity, "angular_deg_s", kMaxAngularDegS},
    {"periodic", "amplitude", kMaxTranslation, "rotate_deg", kMaxRotationDeg},
    {"flinch", "translate", kMaxTranslation, "rotate_deg", kMaxRotationDeg},
};

Eigen::Vector3d vector3(YamlFields& fields, const std::string& key, double limit) {
  return fields.numbers(key, Eigen::VectorXd::Zero(3), -limit, limit);
}

[[noreturn]] void fail(const std::string& source, const std::string& field, const std::string& problem) {
  throw MotionScenarioError(source + ": field '" + field + "': " + problem);
}

// A number the entry must give, in [min, max] (open at the bottom when `open_min`).
double required(YamlFields& fields, const YAML::Node& node, const std::string& key, double min,
                double max, bool open_min, const std::string& source, const std::string& field) {
  if (!node[key]) fail(source, field + "." + key, "missing (a number of seconds is required)");
  const double value = fields.number(key, 0.0, min, max);
  if (open_min && !(value > min)) {
    std::ostringstream problem;
    problem << "expected a number above " << min << ", got " << value;
    fail(source, field + "." + key, problem.str());
  }
  return value;
}

MotionEntry parseEntry(const YAML::Node& node, const std::string& source, const std::string& field) {
  if (!node.IsMap()) fail(source, field, "expected a mapping with one of step, drift, periodic, flinch");
  YamlFields fields(node, source, field);
  int kinds = 0;
  MotionEntry entry;
  for (int k = 0; k < 4; ++k) {
    if (node[kKinds[k].name]) {
      ++kinds;
      entry.kind = static_cast<MotionKind>(k);
    }
  }
  if (kinds != 1) {
    fail(source, field, kinds == 0 ? "no motion: give one of step, drift, periodic, flinch"
                                   : "more than one motion: give one of step, drift, periodic, "
                                     "flinch per entry");
  }
  const KindKeys& keys = kKinds[static_cast<int>(entry.kind)];
  const std::string kind = keys.name;
  const std::string kind_field = field + "." + kind;
  if (!node[kind].IsMap()) fail(source, kind_field, "expected a mapping of fields");
  YamlFields motion = fields.child(kind);
  entry.translation = vector3(motion, keys.translation, keys.translation_limit);
  entry.rotation = vector3(motion, keys.rotation, keys.rotation_limit_deg) * kDegree;
  if (entry.kind != MotionKind::kFlinch) {
    entry.at = required(fields, node, "at", 0.0, kMaxTime, false, source, field);
    // A step needs time to move (a jump would be an infinite velocity); the others run for a while.
    const bool step = entry.kind == MotionKind::kStep;
    entry.duration = required(fields, node, "duration", step ? kMinStepDuration : 0.0, kMaxTime,
                              !step, source, field);
  }
  switch (entry.kind) {
    case MotionKind::kStep:
    case MotionKind::kDrift:
      break;
    case MotionKind::kPeriodic:
      if (!node[kind]["frequency"]) fail(source, kind_field + ".frequency", "missing (a number of Hz is required)");
      entry.frequency = motion.number("frequency", 0.0, 0.0, kMaxFrequency);
      if (!(entry.frequency > 0.0)) fail(source, kind_field + ".frequency", "expected a number above 0 Hz");
      if (std::floor(entry.duration * entry.frequency) < 1.0) {
        fail(source, field + ".duration", "shorter than one period (1/frequency): the motion would never run");
      }
      break;
    case MotionKind::kFlinch: {
      entry.at = fields.number("at", 0.0, 0.0, kMaxTime);
      if (!node[kind]["above_force"]) fail(source, kind_field + ".above_force", "missing (a force in N is required)");
      entry.above_force = motion.number("above_force", 0.0, 0.0, kMaxForce);
      if (!(entry.above_force > 0.0)) fail(source, kind_field + ".above_force", "expected a force above 0 N");
      if (!node[kind]["duration"]) fail(source, kind_field + ".duration", "missing (a number of seconds is required)");
      entry.duration = motion.number("duration", 0.0, kMinStepDuration, kMaxTime);
      const YAML::Node once = node[kind]["once"];
      if (once) {
        if (!isPlainScalar(once)) fail(source, kind_field + ".once", "expected true or false");
        try {
          entry.once = once.as<bool>();
        } catch (const YAML::Exception&) {
          fail(source, kind_field + ".once", "expected true or false");
        }
      }
      motion.text("once", "");  // known
      break;
    }
  }
  motion.rejectUnknown();
  fields.rejectUnknown();
  if (entry.translation.isZero(0.0) && entry.rotation.isZero(0.0)) {
    fail(source, kind_field, "moves nothing: every translation and rotation is zero");
  }
  return entry;
}

// The sine of a periodic entry over its whole periods, 0 outside.
double periodicFactor(const MotionEntry& e, double tau) {
  const double end = std::floor(e.duration * e.frequency) / e.frequency;
  if (tau < 0.0 || tau > end) return 0.0;
  return std::sin(2.0 * M_PI * e.frequency * tau);
}

}  // namespace

bool PhantomPose::atRest() const {
  const Eigen::Quaterniond& q = T_B_A.orientation;
  return T_B_A.position.isZero(0.0) && q.w() == 1.0 && q.vec().isZero(0.0) && twist.isZero(0.0);
}

double minimumJerk(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
}

MotionScenario parseMotionScenario(const std::string& yaml_text, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& error) {
    throw MotionScenarioError(source + ": not valid YAML: " + error.what());
  }
  MotionScenario scenario;
  scenario.source = source;
  try {
    if (!root || !root.IsMap()) {
      throw MotionScenarioError(source + ": expected a mapping with the field 'motion' (a list of motions)");
    }
    if (const std::string repeated = repeatedKey(root); !repeated.empty()) {
      fail(source, repeated, "given twice (a YAML mapping takes each field once)");
    }
    for (const auto& item : root) {
      const std::string key = item.first.as<std::string>();
      if (key != "motion") fail(source, key, "unknown field (known: motion)");
    }
    const YAML::Node list = root["motion"];
    if (!list) fail(source, "motion", "missing (a list of motions; an empty list is a still patient)");
    if (list.IsNull()) return scenario;
    if (!list.IsSequence()) fail(source, "motion", "expected a list of motions");
    if (list.size() > static_cast<std::size_t>(MotionScenario::kMaxMotions)) {
      fail(source, "motion", "at most " + std::to_string(MotionScenario::kMaxMotions) +
                                 " motions, got " + std::to_string(list.size()));
    }
    for (std::size_t i = 0; i < list.size(); ++i) {
      scenario.entries[scenario.count++] = parseEntry(list[i], source, "motion[" + std::to_string(i) + "]");
    }
  } catch (const ConfigError& error) {
    throw MotionScenarioError(error.what());
  }
  return scenario;
}

MotionScenario loadMotionScenario(const std::string& path) {
  std::ifstream file(path);
  if (!file) throw MotionScenarioError(path + ": cannot open the motion scenario");
  std::stringstream text;
  text << file.rdbuf();
  return parseMotionScenario(text.str(), path);
}

Pose phantomPoseFromDisplacement(const ArmDisplacement& displacement, const Eigen::Vector3d& origin,
                                 const Eigen::Matrix3d& R_A_K) {
  Pose pose;
  const double angle = displacement.rotation.norm();
  if (angle > 0.0) {
    // Rotation about K's axes: R_A_K·Rot(θ)·R_A_Kᵀ, i.e. about the axis R_A_K·θ in A (= B at rest).
    const Eigen::Vector3d axis = R_A_K * (displacement.rotation / angle);
    pose.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(angle, axis.normalized()));
  }
  const Eigen::Matrix3d R = pose.orientation.toRotationMatrix();
  // T_B_A = T_A_K·D·T_A_K⁻¹: K's origin moves to origin + R_A_K·p, A's origin goes with it.
  pose.position = R_A_K * displacement.translation + (origin - R * origin);
  return pose;
}

PatientMotion::PatientMotion(const MotionScenario& scenario, const Phantom& phantom)
    : scenario_(scenario) {
  const auto& o = phantom.spec().arm.origin;
  origin_ = Eigen::Vector3d(o[0], o[1], o[2]);
  R_A_K_.col(0) = phantom.axisDirection();
  R_A_K_.col(1) = phantom.lateralDirection();
  R_A_K_.col(2) = Eigen::Vector3d::UnitZ();
}

ArmDisplacement PatientMotion::displacement(double t) const {
  ArmDisplacement d;
  for (int i = 0; i < scenario_.count; ++i) {
    const MotionEntry& e = scenario_.entries[i];
    const double tau = t - e.at;
    double factor = 0.0;
    switch (e.kind) {
      case MotionKind::kStep:
        factor = tau <= 0.0 ? 0.0 : minimumJerk(tau / e.duration);
        break;
      case MotionKind::kDrift:
        factor = std::clamp(tau, 0.0, e.duration);
        break;
      case MotionKind::kPeriodic:
        factor = periodicFactor(e, tau);
        break;
      case MotionKind::kFlinch: {
        const FlinchState& f = flinch_[i];
        if (f.firings > 0) factor = (f.firings - 1) + minimumJerk((t - f.started) / e.duration);
        break;
      }
    }
    if (factor == 0.0) continue;
    d.translation += factor * e.translation;
    d.rotation += factor * e.rotation;
  }
  return d;
}

Pose PatientMotion::pose(double t) const {
  return phantomPoseFromDisplacement(displacement(t), origin_, R_A_K_);
}

void PatientMotion::noteContactForce(double t, double force) {
  for (int i = 0; i < scenario_.count; ++i) {
    const MotionEntry& e = scenario_.entries[i];
    if (e.kind != MotionKind::kFlinch || t < e.at) continue;
    FlinchState& f = flinch_[i];
    if (f.armed && force > e.above_force) {
      ++f.firings;
      f.started = t;
      f.armed = false;
    } else if (!f.armed && !e.once && force < e.above_force && t >= f.started + e.duration) {
      f.armed = true;
    }
  }
}

void PatientMotion::reset() { flinch_.fill(FlinchState{}); }

}  // namespace robdvt
