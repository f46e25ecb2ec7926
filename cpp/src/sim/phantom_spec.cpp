#include "robdvt/sim/phantom_spec.h"

#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <initializer_list>
#include <iomanip>
#include <limits>
#include <set>
#include <sstream>

#include "robdvt/core/yaml_fields.h"
#include "robdvt/robot/panda_limits.h"

namespace robdvt {
namespace {

std::string formatNumber(double value) {
  std::ostringstream out;
  out << std::setprecision(6) << value;
  return out.str();
}

// Shortest decimal text that parses back to exactly `value`.
std::string exactNumber(double value) {
  for (int digits = 15; digits <= 17; ++digits) {
    std::ostringstream out;
    out << std::setprecision(digits) << value;
    if (std::stod(out.str()) == value) return out.str();
  }
  std::ostringstream out;
  out << std::setprecision(17) << value;
  return out.str();
}

std::string joinPath(const std::string& parent, const std::string& key) {
  return parent.empty() ? key : parent + "." + key;
}

std::string indexPath(const std::string& parent, std::size_t index) {
  return parent + "[" + std::to_string(index) + "]";
}

std::string describeNode(const YAML::Node& node) {
  switch (node.Type()) {
    case YAML::NodeType::Null: return "null";
    case YAML::NodeType::Sequence: return "a list of " + std::to_string(node.size()) + " items";
    case YAML::NodeType::Map: return "a mapping";
    case YAML::NodeType::Scalar:
      return isPlainScalar(node) ? "'" + node.Scalar() + "'" : "the text \"" + node.Scalar() + "\"";
    default: return "nothing";
  }
}

class SpecReader {
 public:
  explicit SpecReader(const std::string& source) : source_(source) {}

  [[noreturn]] void fail(const std::string& path, const std::string& what) const {
    throw PhantomSpecError(source_ + ": field '" + path + "': " + what);
  }

  // Rejects unknown and repeated keys; the node must be a mapping.
  void checkMapping(const YAML::Node& node, const std::string& path,
                    std::initializer_list<const char*> known) const {
    if (!node.IsMap()) fail(path, "expected a mapping, got " + describeNode(node));
    std::set<std::string> seen;
    for (const auto& item : node) {
      const std::string key = item.first.Scalar();
      bool is_known = false;
      for (const char* name : known) is_known = is_known || key == name;
      if (!is_known) {
        std::string list;
        for (const char* name : known) list += (list.empty() ? "" : ", ") + std::string(name);
        fail(joinPath(path, key), "unknown field (known: " + list + ")");
      }
      if (!seen.insert(key).second) fail(joinPath(path, key), "given more than once");
    }
  }

  double number(const YAML::Node& node, const std::string& path) const {
    double value = 0.0;
    if (!isPlainScalar(node) || !YAML::convert<double>::decode(node, value)) {
      fail(path, "expected a number, got " + describeNode(node));
    }
    if (!std::isfinite(value)) fail(path, "expected a finite number, got " + describeNode(node));
    return value;
  }

  long long integer(const YAML::Node& node, const std::string& path) const {
    long long value = 0;
    if (!isPlainScalar(node) || !YAML::convert<long long>::decode(node, value)) {
      fail(path, "expected an integer, got " + describeNode(node));
    }
    return value;
  }

  std::uint64_t unsignedInteger(const YAML::Node& node, const std::string& path) const {
    const std::string expected = "expected a non-negative integer, got ";
    if (!isPlainScalar(node) || node.Scalar().empty()) fail(path, expected + describeNode(node));
    for (char c : node.Scalar()) {
      if (c < '0' || c > '9') fail(path, expected + describeNode(node));
    }
    std::uint64_t value = 0;
    if (!YAML::convert<std::uint64_t>::decode(node, value)) {
      fail(path, "expected an integer below 2^64, got " + describeNode(node));
    }
    return value;
  }

  bool boolean(const YAML::Node& node, const std::string& path) const {
    bool value = false;
    if (!isPlainScalar(node) || !YAML::convert<bool>::decode(node, value)) {
      fail(path, "expected true or false, got " + describeNode(node));
    }
    return value;
  }

  std::string text(const YAML::Node& node, const std::string& path) const {
    if (!node.IsScalar()) fail(path, "expected a string, got " + describeNode(node));
    return node.Scalar();
  }

  template <std::size_t N>
  std::array<double, N> fixedList(const YAML::Node& node, const std::string& path,
                                  const std::string& kind) const {
    const std::string expected = "expected a list of " + std::to_string(N) + " " + kind + ", got ";
    if (!node.IsSequence()) fail(path, expected + describeNode(node));
    if (node.size() != N) fail(path, expected + std::to_string(node.size()) + " items");
    std::array<double, N> values{};
    for (std::size_t i = 0; i < N; ++i) values[i] = number(node[i], indexPath(path, i));
    return values;
  }

  std::vector<double> list(const YAML::Node& node, const std::string& path) const {
    if (!node.IsSequence() || node.size() == 0) {
      fail(path, "expected a non-empty list of numbers, got " + describeNode(node));
    }
    std::vector<double> values;
    for (std::size_t i = 0; i < node.size(); ++i) values.push_back(number(node[i], indexPath(path, i)));
    return values;
  }

 private:
  std::string source_;
};

void readBumps(const SpecReader& reader, const YAML::Node& node, const std::string& path,
               PhantomBumpsSpec* bumps) {
  reader.checkMapping(node, path, {"count", "amplitude", "width"});
  if (node["count"]) {
    const long long count = reader.integer(node["count"], joinPath(path, "count"));
    if (count < 0 || count > 100000) {
      reader.fail(joinPath(path, "count"), "must be in [0, 100000], got " + std::to_string(count));
    }
    bumps->count = static_cast<int>(count);
  }
  if (node["amplitude"]) bumps->amplitude = reader.number(node["amplitude"], joinPath(path, "amplitude"));
  if (node["width"]) bumps->width = reader.number(node["width"], joinPath(path, "width"));
}

void readArm(const SpecReader& reader, const YAML::Node& node, const std::string& path,
             PhantomArmSpec* arm) {
  reader.checkMapping(node, path,
                      {"origin", "yaw_deg", "length", "radius", "flatten", "bumps", "stiffness", "damping"});
  if (node["origin"]) arm->origin = reader.fixedList<3>(node["origin"], joinPath(path, "origin"), "numbers");
  if (node["yaw_deg"]) arm->yaw_deg = reader.number(node["yaw_deg"], joinPath(path, "yaw_deg"));
  if (node["length"]) arm->length = reader.number(node["length"], joinPath(path, "length"));
  if (node["radius"]) {
    arm->radius = reader.fixedList<2>(node["radius"], joinPath(path, "radius"), "positive numbers");
  }
  if (node["flatten"]) arm->flatten = reader.number(node["flatten"], joinPath(path, "flatten"));
  if (node["bumps"]) readBumps(reader, node["bumps"], joinPath(path, "bumps"), &arm->bumps);
  if (node["stiffness"]) arm->stiffness = reader.number(node["stiffness"], joinPath(path, "stiffness"));
  if (node["damping"]) arm->damping = reader.number(node["damping"], joinPath(path, "damping"));
}

// The target vein (`other` false) or one of `other_veins` (which must name its id and course and
// may give its extent and merge).
void readVein(const SpecReader& reader, const YAML::Node& node, const std::string& path, bool other,
              PhantomVeinSpec* vein) {
  if (other) {
    reader.checkMapping(node, path, {"id", "radius", "depth", "lateral", "collapse_force", "from", "to", "merge_into",
                                     "merge_length"});
    for (const char* required : {"id", "depth", "lateral"}) {
      if (!node[required]) reader.fail(joinPath(path, required), "required (every other vein names its id and course)");
    }
  } else {
    reader.checkMapping(node, path, {"id", "radius", "depth", "lateral", "collapse_force"});
  }
  if (node["id"]) vein->id = reader.text(node["id"], joinPath(path, "id"));
  if (node["radius"]) vein->radius = reader.number(node["radius"], joinPath(path, "radius"));
  if (node["depth"]) vein->depth = reader.list(node["depth"], joinPath(path, "depth"));
  if (node["lateral"]) vein->lateral = reader.list(node["lateral"], joinPath(path, "lateral"));
  if (node["collapse_force"]) {
    vein->collapse_force = reader.number(node["collapse_force"], joinPath(path, "collapse_force"));
  }
  if (node["from"]) vein->from = reader.number(node["from"], joinPath(path, "from"));
  if (node["to"]) vein->to = reader.number(node["to"], joinPath(path, "to"));
  if (node["merge_into"]) vein->merge_into = reader.text(node["merge_into"], joinPath(path, "merge_into"));
  if (node["merge_length"]) vein->merge_length = reader.number(node["merge_length"], joinPath(path, "merge_length"));
}

void readOtherVeins(const SpecReader& reader, const YAML::Node& node, const std::string& path,
                    std::vector<PhantomVeinSpec>* veins) {
  if (!node.IsSequence()) reader.fail(path, "expected a list of veins, got " + describeNode(node));
  veins->clear();
  for (std::size_t i = 0; i < node.size(); ++i) {
    PhantomVeinSpec vein;
    readVein(reader, node[i], indexPath(path, i), true, &vein);
    veins->push_back(vein);
  }
}

void readArtery(const SpecReader& reader, const YAML::Node& node, const std::string& path,
                PhantomArterySpec* artery) {
  reader.checkMapping(node, path,
                      {"radius", "lateral_from_vein", "depth_from_vein", "pulse", "heart_rate_bpm", "collapse_force"});
  if (node["radius"]) artery->radius = reader.number(node["radius"], joinPath(path, "radius"));
  if (node["lateral_from_vein"]) {
    artery->lateral_from_vein = reader.number(node["lateral_from_vein"], joinPath(path, "lateral_from_vein"));
  }
  if (node["depth_from_vein"]) {
    artery->depth_from_vein = reader.number(node["depth_from_vein"], joinPath(path, "depth_from_vein"));
  }
  if (node["pulse"]) artery->pulse = reader.number(node["pulse"], joinPath(path, "pulse"));
  if (node["heart_rate_bpm"]) artery->heart_rate_bpm = reader.number(node["heart_rate_bpm"], joinPath(path, "heart_rate_bpm"));
  if (node["collapse_force"]) artery->collapse_force = reader.number(node["collapse_force"], joinPath(path, "collapse_force"));
}

void readThrombi(const SpecReader& reader, const YAML::Node& node, const std::string& path,
                 std::vector<PhantomThrombusSpec>* thrombi) {
  if (!node.IsSequence()) reader.fail(path, "expected a list of thrombi, got " + describeNode(node));
  thrombi->clear();
  for (std::size_t i = 0; i < node.size(); ++i) {
    const std::string item_path = indexPath(path, i);
    const YAML::Node item = node[i];
    reader.checkMapping(item, item_path, {"from", "to", "residual_open", "compliance", "vein"});
    PhantomThrombusSpec thrombus;
    for (const char* required : {"from", "to"}) {
      if (!item[required]) reader.fail(joinPath(item_path, required), "required (a fraction of the arm length)");
    }
    thrombus.from = reader.number(item["from"], joinPath(item_path, "from"));
    thrombus.to = reader.number(item["to"], joinPath(item_path, "to"));
    if (item["residual_open"]) {
      thrombus.residual_open = reader.number(item["residual_open"], joinPath(item_path, "residual_open"));
    }
    if (item["compliance"]) thrombus.compliance = reader.number(item["compliance"], joinPath(item_path, "compliance"));
    if (item["vein"]) thrombus.vein = reader.text(item["vein"], joinPath(item_path, "vein"));
    thrombi->push_back(thrombus);
  }
}

void readCouplingLoss(const SpecReader& reader, const YAML::Node& node, const std::string& path,
                      std::vector<PhantomCouplingLossSpec>* patches) {
  if (!node.IsSequence()) reader.fail(path, "expected a list of skin patches without gel, got " + describeNode(node));
  patches->clear();
  for (std::size_t i = 0; i < node.size(); ++i) {
    const std::string item_path = indexPath(path, i);
    const YAML::Node item = node[i];
    reader.checkMapping(item, item_path, {"from", "to", "lateral", "gap"});
    PhantomCouplingLossSpec patch;
    for (const char* required : {"from", "to"}) {
      if (!item[required]) reader.fail(joinPath(item_path, required), "required (a fraction of the arm length)");
    }
    patch.from = reader.number(item["from"], joinPath(item_path, "from"));
    patch.to = reader.number(item["to"], joinPath(item_path, "to"));
    if (item["lateral"]) patch.lateral = reader.fixedList<2>(item["lateral"], joinPath(item_path, "lateral"), "numbers (m)");
    if (item["gap"]) patch.gap = reader.number(item["gap"], joinPath(item_path, "gap"));
    patches->push_back(patch);
  }
}

void readUltrasound(const SpecReader& reader, const YAML::Node& node, const std::string& path,
                    PhantomUltrasoundSpec* ultrasound) {
  reader.checkMapping(node, path, {"depth", "gain_db"});
  if (node["depth"]) ultrasound->depth = reader.number(node["depth"], joinPath(path, "depth"));
  if (node["gain_db"]) ultrasound->gain_db = reader.number(node["gain_db"], joinPath(path, "gain_db"));
}

void readStickers(const SpecReader& reader, const YAML::Node& node, const std::string& path,
                  PhantomStickersSpec* stickers) {
  reader.checkMapping(node, path, {"start", "end"});
  if (node["start"]) stickers->start = reader.number(node["start"], joinPath(path, "start"));
  if (node["end"]) stickers->end = reader.number(node["end"], joinPath(path, "end"));
}

// A {force: N, torque: N·m} pair.
void readForceTorque(const SpecReader& reader, const YAML::Node& node, const std::string& path,
                     double* force, double* torque) {
  reader.checkMapping(node, path, {"force", "torque"});
  if (node["force"]) *force = reader.number(node["force"], joinPath(path, "force"));
  if (node["torque"]) *torque = reader.number(node["torque"], joinPath(path, "torque"));
}

void readFt(const SpecReader& reader, const YAML::Node& node, const std::string& path, FtSensorNoise* ft) {
  reader.checkMapping(node, path, {"noise", "drift", "initial_bias", "bandwidth"});
  if (node["noise"]) {
    readForceTorque(reader, node["noise"], joinPath(path, "noise"), &ft->force_noise, &ft->torque_noise);
  }
  if (node["drift"]) {
    readForceTorque(reader, node["drift"], joinPath(path, "drift"), &ft->force_drift, &ft->torque_drift);
  }
  if (node["initial_bias"]) {
    const std::array<double, 6> bias =
        reader.fixedList<6>(node["initial_bias"], joinPath(path, "initial_bias"), "numbers (N ×3, N·m ×3)");
    ft->initial_bias = Eigen::Map<const Vector6d>(bias.data());
  }
  if (node["bandwidth"]) ft->bandwidth = reader.number(node["bandwidth"], joinPath(path, "bandwidth"));
}

void readSensors(const SpecReader& reader, const YAML::Node& node, const std::string& path,
                 PhantomSensorsSpec* sensors) {
  reader.checkMapping(node, path, {"noise_seed", "depth_noise", "ft", "joint_torque", "hand_eye_error"});
  if (node["noise_seed"]) sensors->noise_seed = reader.unsignedInteger(node["noise_seed"], joinPath(path, "noise_seed"));
  if (node["depth_noise"]) sensors->depth_noise = reader.number(node["depth_noise"], joinPath(path, "depth_noise"));
  if (node["ft"]) readFt(reader, node["ft"], joinPath(path, "ft"), &sensors->ft);
  if (node["joint_torque"]) {
    const std::string jt_path = joinPath(path, "joint_torque");
    const YAML::Node jt = node["joint_torque"];
    reader.checkMapping(jt, jt_path, {"noise", "estimate_bandwidth"});
    if (jt["noise"]) sensors->joint_torque.noise = reader.number(jt["noise"], joinPath(jt_path, "noise"));
    if (jt["estimate_bandwidth"]) {
      sensors->joint_torque.estimate_bandwidth =
          reader.number(jt["estimate_bandwidth"], joinPath(jt_path, "estimate_bandwidth"));
    }
  }
  if (node["hand_eye_error"]) {
    const std::string he_path = joinPath(path, "hand_eye_error");
    const YAML::Node he = node["hand_eye_error"];
    reader.checkMapping(he, he_path, {"translation", "rotation_deg"});
    auto& error = sensors->hand_eye_error;
    if (he["translation"]) error.translation = reader.number(he["translation"], joinPath(he_path, "translation"));
    if (he["rotation_deg"]) error.rotation_deg = reader.number(he["rotation_deg"], joinPath(he_path, "rotation_deg"));
  }
}

void readTissue(const SpecReader& reader, const YAML::Node& node, const std::string& path,
                PhantomTissueSpec* tissue) {
  reader.checkMapping(node, path, {"growth", "relaxation", "variation"});
  if (node["growth"]) tissue->growth = reader.number(node["growth"], joinPath(path, "growth"));
  if (node["relaxation"]) {
    const std::string r_path = joinPath(path, "relaxation");
    const YAML::Node r = node["relaxation"];
    reader.checkMapping(r, r_path, {"fraction", "time_constant"});
    if (r["fraction"]) tissue->relaxation.fraction = reader.number(r["fraction"], joinPath(r_path, "fraction"));
    if (r["time_constant"]) {
      tissue->relaxation.time_constant = reader.number(r["time_constant"], joinPath(r_path, "time_constant"));
    }
  }
  if (node["variation"]) {
    const std::string v_path = joinPath(path, "variation");
    const YAML::Node v = node["variation"];
    reader.checkMapping(v, v_path, {"along", "around"});
    if (v["along"]) tissue->variation.along = reader.number(v["along"], joinPath(v_path, "along"));
    if (v["around"]) tissue->variation.around = reader.number(v["around"], joinPath(v_path, "around"));
  }
}

void readPlant(const SpecReader& reader, const YAML::Node& node, const std::string& path,
               PhantomPlantSpec* plant) {
  reader.checkMapping(node, path,
                      {"ideal", "friction", "friction_compensation", "rotor_inertia", "payload_error"});
  if (node["ideal"]) plant->ideal = reader.boolean(node["ideal"], joinPath(path, "ideal"));
  if (node["friction_compensation"]) {
    plant->friction_compensation =
        reader.number(node["friction_compensation"], joinPath(path, "friction_compensation"));
  }
  if (node["friction"]) {
    const std::string f_path = joinPath(path, "friction");
    const YAML::Node f = node["friction"];
    reader.checkMapping(f, f_path, {"coulomb", "velocity", "offset", "viscous"});
    PhantomFrictionSpec& friction = plant->friction;
    if (f["coulomb"]) friction.coulomb = reader.fixedList<7>(f["coulomb"], joinPath(f_path, "coulomb"), "N·m, one per joint");
    if (f["velocity"]) {
      friction.velocity = reader.fixedList<7>(f["velocity"], joinPath(f_path, "velocity"), "rad/s, one per joint");
    }
    if (f["offset"]) friction.offset = reader.fixedList<7>(f["offset"], joinPath(f_path, "offset"), "rad/s, one per joint");
    if (f["viscous"]) {
      friction.viscous = reader.fixedList<7>(f["viscous"], joinPath(f_path, "viscous"), "N·m·s/rad, one per joint");
    }
  }
  if (node["rotor_inertia"]) {
    plant->rotor_inertia =
        reader.fixedList<7>(node["rotor_inertia"], joinPath(path, "rotor_inertia"), "kg·m², one per joint");
  }
  if (node["payload_error"]) {
    const std::string p_path = joinPath(path, "payload_error");
    const YAML::Node p = node["payload_error"];
    reader.checkMapping(p, p_path, {"mass", "com"});
    if (p["mass"]) plant->payload_error.mass = reader.number(p["mass"], joinPath(p_path, "mass"));
    if (p["com"]) plant->payload_error.com = reader.fixedList<3>(p["com"], joinPath(p_path, "com"), "numbers (m, in S)");
  }
}

// ------------------------------------------------------------------ validation

class SpecChecker {
 public:
  explicit SpecChecker(const std::string& source) : source_(source) {}

  [[noreturn]] void fail(const std::string& path, const std::string& what) const {
    throw PhantomSpecError(source_ + ": field '" + path + "': " + what);
  }
  void finite(double value, const std::string& path) const {
    if (!std::isfinite(value)) fail(path, "must be a finite number, got " + formatNumber(value));
  }
  void positive(double value, const std::string& path) const {
    finite(value, path);
    if (!(value > 0.0)) fail(path, "must be positive, got " + formatNumber(value));
  }
  void nonNegative(double value, const std::string& path) const {
    finite(value, path);
    if (!(value >= 0.0)) fail(path, "must be non-negative, got " + formatNumber(value));
  }
  void fraction(double value, const std::string& path) const {
    finite(value, path);
    if (!(value >= 0.0 && value <= 1.0)) fail(path, "must be a fraction in [0, 1], got " + formatNumber(value));
  }
  // The physically plausible range of a field: [lo, hi] in `unit`, `why` says what bounds it.
  void within(double value, double lo, double hi, const std::string& path, const std::string& unit,
              const std::string& why) const {
    finite(value, path);
    if (!(value >= lo && value <= hi)) {
      fail(path, "must be in [" + formatNumber(lo) + ", " + formatNumber(hi) + "] " + unit + " (" + why + "), got " +
                     formatNumber(value));
    }
  }

 private:
  std::string source_;
};

// Thickness of the undisturbed elliptical cross-section (semi-axes r, flatten·r) at lateral offset u.
double ellipseThickness(double r, double flatten, double u) {
  const double x = u / r;
  return x * x >= 1.0 ? 0.0 : flatten * r * std::sqrt(1.0 - x * x);
}

std::string knownIds(const std::set<std::string>& ids) {
  std::string list;
  for (const std::string& id : ids) list += (list.empty() ? "" : ", ") + id;
  return list;
}

// One vein's own fields and control points (the target vein's or one of other_veins').
void checkVein(const SpecChecker& check, const PhantomArmSpec& arm, const PhantomVeinSpec& vein,
               const std::string& path) {
  const bool id_ok = !vein.id.empty() && vein.id.size() <= 32 &&
                     std::all_of(vein.id.begin(), vein.id.end(), [](char c) {
                       return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
                     });
  if (!id_ok) check.fail(path + ".id", "must be 1–32 letters, digits, '_' or '-', got '" + vein.id + "'");
  check.within(vein.radius, kVeinRadiusMin, kVeinRadiusMax, path + ".radius", "m", "an upper-limb vein");
  if (vein.depth.empty()) check.fail(path + ".depth", "must have at least one control point");
  if (vein.lateral.empty()) check.fail(path + ".lateral", "must have at least one control point");
  if (vein.depth.size() != vein.lateral.size()) {
    check.fail(path + ".depth", "must have the same number of points as '" + path + ".lateral' (" +
                                    std::to_string(vein.depth.size()) + " vs " + std::to_string(vein.lateral.size()) +
                                    ")");
  }
  if (vein.depth.size() > kMaxVeinControlPoints) {
    check.fail(path + ".depth", "must have at most " + std::to_string(kMaxVeinControlPoints) + " control points, got " +
                                    std::to_string(vein.depth.size()));
  }
  check.within(vein.collapse_force, kCollapseForceMin, kCollapseForceMax, path + ".collapse_force", "N",
               "a healthy vein closes below the exam's force ceiling");
  const std::size_t points = vein.depth.size();
  for (std::size_t i = 0; i < points; ++i) {
    const double t = points == 1 ? 0.0 : static_cast<double>(i) / static_cast<double>(points - 1);
    const double r = arm.radius[0] + (arm.radius[1] - arm.radius[0]) * t;
    const std::string depth_path = indexPath(path + ".depth", i);
    const std::string lateral_path = indexPath(path + ".lateral", i);
    const double depth = vein.depth[i];
    const double lateral = vein.lateral[i];
    check.finite(depth, depth_path);
    check.finite(lateral, lateral_path);
    if (!(depth > vein.radius)) {
      check.fail(depth_path, "must be deeper than '" + path + ".radius' (" + formatNumber(vein.radius) + "), got " +
                                 formatNumber(depth));
    }
    if (!(depth < arm.flatten * r)) {
      check.fail(depth_path, "must be shallower than the arm's vertical semi-axis at t=" + formatNumber(t) + " (" +
                                 formatNumber(arm.flatten * r) + "), got " + formatNumber(depth));
    }
    if (!(std::abs(lateral) + vein.radius < r)) {
      check.fail(lateral_path, "puts the vein outside the arm: |lateral| + vein radius must be below the arm's "
                               "radius at t=" + formatNumber(t) + " (" + formatNumber(r) + "), got " +
                                   formatNumber(lateral));
    }
    if (!(depth + vein.radius < ellipseThickness(r, arm.flatten, lateral))) {
      check.fail(depth_path, "puts the vein through the table: depth + radius = " + formatNumber(depth + vein.radius) +
                                 " but the arm is " + formatNumber(ellipseThickness(r, arm.flatten, lateral)) +
                                 " thick at t=" + formatNumber(t) + ", lateral " + formatNumber(lateral));
    }
  }
}

}  // namespace

void validatePhantomSpec(const PhantomSpec& spec, const std::string& source_name) {
  const SpecChecker check(source_name);
  if (spec.name.empty()) check.fail("name", "must not be empty");

  const PhantomArmSpec& arm = spec.arm;
  const char* origin_why[3] = {"in front of the robot base", "beside the robot base",
                               "the table top near the robot base's height"};
  for (std::size_t i = 0; i < 3; ++i) {
    check.within(arm.origin[i], kArmOriginMin[i], kArmOriginMax[i], indexPath("arm.origin", i), "m", origin_why[i]);
  }
  check.within(arm.yaw_deg, -360.0, 360.0, "arm.yaw_deg", "deg", "one turn either way");
  check.within(arm.length, kArmLengthMin, kArmLengthMax, "arm.length", "m", "a forearm to a whole upper limb");
  for (std::size_t i = 0; i < 2; ++i) {
    check.within(arm.radius[i], kArmRadiusMin, kArmRadiusMax, indexPath("arm.radius", i), "m",
                 "a slim wrist to a large upper arm");
  }
  check.finite(arm.flatten, "arm.flatten");
  if (!(arm.flatten >= kArmFlattenMin && arm.flatten <= 1.0)) {
    check.fail("arm.flatten", "must be in (0, 1] (vertical / horizontal semi-axis) and at least " +
                                  formatNumber(kArmFlattenMin) + " (a limb, not a slab), got " + formatNumber(arm.flatten));
  }
  const double taper = (arm.radius[1] - arm.radius[0]) / arm.length;
  if (!(std::abs(taper) < 0.5)) {
    check.fail("arm.radius", "taper (radius[1] - radius[0]) / length = " + formatNumber(taper) +
                                 " is too steep (|taper| must be below 0.5)");
  }
  const Eigen::Vector2d start(arm.origin[0], arm.origin[1]);
  const double yaw = arm.yaw_deg * 3.14159265358979323846 / 180.0;
  const Eigen::Vector2d end = start + arm.length * Eigen::Vector2d(std::cos(yaw), std::sin(yaw));
  for (const auto& [point, where] : {std::pair{start, "proximal"}, std::pair{end, "distal"}}) {
    if (!(point.norm() <= kRobotReach)) {
      check.fail("arm.origin", std::string("puts the arm's ") + where + " end " + formatNumber(point.norm()) +
                                   " m from the robot base, beyond the Panda's reach (" + formatNumber(kRobotReach) +
                                   " m)");
    }
  }
  if (arm.bumps.count < 0 || arm.bumps.count > kMaxBumps) {
    check.fail("arm.bumps.count", "must be in [0, " + std::to_string(kMaxBumps) + "], got " +
                                      std::to_string(arm.bumps.count));
  }
  check.within(arm.bumps.amplitude, 0.0, 0.01, "arm.bumps.amplitude", "m", "skin relief, not a second limb");
  check.within(arm.bumps.width, 0.002, 0.1, "arm.bumps.width", "m", "1σ of a bump on the skin");
  check.within(arm.stiffness, kTissueStiffnessMin, kTissueStiffnessMax, "arm.stiffness", "N/m",
               "soft tissue under a probe face");
  check.within(arm.damping, 0.0, 500.0, "arm.damping", "N·s/m", "soft tissue under a probe face");

  checkVein(check, arm, spec.vein, "vein");
  std::set<std::string> ids{spec.vein.id};
  for (std::size_t k = 0; k < spec.other_veins.size(); ++k) {
    const PhantomVeinSpec& other = spec.other_veins[k];
    const std::string path = indexPath("other_veins", k);
    checkVein(check, arm, other, path);
    if (!ids.insert(other.id).second) check.fail(path + ".id", "'" + other.id + "' names another vein already");
  }
  for (std::size_t k = 0; k < spec.other_veins.size(); ++k) {
    const PhantomVeinSpec& other = spec.other_veins[k];
    const std::string path = indexPath("other_veins", k);
    check.fraction(other.from, path + ".from");
    check.fraction(other.to, path + ".to");
    if (!(other.to - other.from >= kMinVeinExtent)) {
      check.fail(path + ".to", "must be at least " + formatNumber(kMinVeinExtent) + " beyond 'from' (" +
                                   formatNumber(other.from) + "), got " + formatNumber(other.to));
    }
    if (other.merge_into.empty()) {
      if (other.merge_length != 0.0) {
        check.fail(path + ".merge_length", "is only meaningful with 'merge_into' (the vein it parts from)");
      }
      continue;
    }
    if (other.merge_into == other.id || !ids.count(other.merge_into)) {
      check.fail(path + ".merge_into", "must name another vein (" + knownIds(ids) + "), got '" + other.merge_into + "'");
    }
    for (std::size_t j = 0; j < spec.other_veins.size(); ++j) {
      if (spec.other_veins[j].id == other.merge_into && !spec.other_veins[j].merge_into.empty()) {
        check.fail(path + ".merge_into", "'" + other.merge_into + "' merges into another vein itself: merge into a vein "
                                         "that does not");
      }
    }
    check.finite(other.merge_length, path + ".merge_length");
    if (!(other.merge_length > 0.0 && other.merge_length <= other.to - other.from)) {
      check.fail(path + ".merge_length", "must be in (0, to − from] = (0, " + formatNumber(other.to - other.from) +
                                             "] (the segment over which the veins part), got " +
                                             formatNumber(other.merge_length));
    }
  }

  const PhantomArterySpec& artery = spec.artery;
  const PhantomVeinSpec& vein = spec.vein;
  check.within(artery.radius, kArteryRadiusMin, kArteryRadiusMax, "artery.radius", "m", "an upper-limb artery");
  check.within(artery.lateral_from_vein, -kArteryOffsetMax, kArteryOffsetMax, "artery.lateral_from_vein", "m",
               "an artery beside its vein");
  check.within(artery.depth_from_vein, -kArteryOffsetMax, kArteryOffsetMax, "artery.depth_from_vein", "m",
               "an artery beside its vein");
  check.within(artery.pulse, 0.0, 0.15, "artery.pulse", "of its radius", "an arterial pulse");
  check.within(artery.heart_rate_bpm, 40.0, 180.0, "artery.heart_rate_bpm", "beats per minute", "a patient's heart");
  check.within(artery.collapse_force, 20.0, 1000.0, "artery.collapse_force", "N",
               "an artery flattens far less under the probe than a vein");
  const double separation = std::hypot(artery.lateral_from_vein, artery.depth_from_vein);
  if (!(separation > vein.radius + artery.radius)) {
    check.fail("artery", "the artery overlaps the vein: centres " + formatNumber(separation) +
                             " m apart, radii sum to " + formatNumber(vein.radius + artery.radius) + " m");
  }
  const std::size_t points = vein.depth.size();
  for (std::size_t i = 0; i < points; ++i) {
    const double t = points == 1 ? 0.0 : static_cast<double>(i) / static_cast<double>(points - 1);
    const double r = arm.radius[0] + (arm.radius[1] - arm.radius[0]) * t;
    const double artery_depth = vein.depth[i] + artery.depth_from_vein;
    const double artery_lateral = vein.lateral[i] + artery.lateral_from_vein;
    if (!(artery_depth > artery.radius)) {
      check.fail("artery.depth_from_vein", "puts the artery above the skin at t=" + formatNumber(t) + " (depth " +
                                               formatNumber(artery_depth) + " m)");
    }
    if (!(std::abs(artery_lateral) + artery.radius < r &&
          artery_depth + artery.radius < ellipseThickness(r, arm.flatten, artery_lateral))) {
      check.fail("artery", "puts the artery outside the arm at t=" + formatNumber(t) + " (lateral " +
                               formatNumber(artery_lateral) + " m, depth " + formatNumber(artery_depth) + " m)");
    }
  }

  for (std::size_t i = 0; i < spec.thrombi.size(); ++i) {
    const PhantomThrombusSpec& thrombus = spec.thrombi[i];
    const std::string path = indexPath("thrombi", i);
    check.fraction(thrombus.from, path + ".from");
    check.fraction(thrombus.to, path + ".to");
    if (!(thrombus.to > thrombus.from)) {
      check.fail(path + ".to", "must be greater than 'from' (" + formatNumber(thrombus.from) + "), got " +
                                   formatNumber(thrombus.to));
    }
    check.fraction(thrombus.residual_open, path + ".residual_open");
    check.fraction(thrombus.compliance, path + ".compliance");
    if (thrombus.vein.empty()) continue;
    const PhantomVeinSpec* host = thrombus.vein == vein.id ? &vein : nullptr;
    for (const PhantomVeinSpec& other : spec.other_veins) {
      if (other.id == thrombus.vein) host = &other;
    }
    if (host == nullptr) {
      check.fail(path + ".vein", "must name a vein (" + knownIds(ids) + "), got '" + thrombus.vein + "'");
    }
    if (!(thrombus.to > host->from && thrombus.from < host->to)) {
      check.fail(path + ".vein", "'" + host->id + "' runs over [" + formatNumber(host->from) + ", " +
                                     formatNumber(host->to) + "] of the arm only, the thrombus lies outside it");
    }
  }

  for (std::size_t i = 0; i < spec.coupling_loss.size(); ++i) {
    const PhantomCouplingLossSpec& patch = spec.coupling_loss[i];
    const std::string path = indexPath("coupling_loss", i);
    check.fraction(patch.from, path + ".from");
    check.fraction(patch.to, path + ".to");
    if (!(patch.to > patch.from)) {
      check.fail(path + ".to", "must be greater than 'from' (" + formatNumber(patch.from) + "), got " +
                                   formatNumber(patch.to));
    }
    for (std::size_t k = 0; k < 2; ++k) {
      check.within(patch.lateral[k], -kArmRadiusMax, kArmRadiusMax, indexPath(path + ".lateral", k), "m",
                   "across the arm from its ridge");
    }
    if (!(patch.lateral[1] > patch.lateral[0])) {
      check.fail(path + ".lateral", "must be [left edge, right edge] with the right edge beyond the left, got [" +
                                        formatNumber(patch.lateral[0]) + ", " + formatNumber(patch.lateral[1]) + "]");
    }
    check.within(patch.gap, 0.0, 0.01, path + ".gap", "m", "the indentation that squeezes out an air film");
  }

  const PhantomUltrasoundSpec& ultrasound = spec.ultrasound;
  check.finite(ultrasound.depth, "ultrasound.depth");
  bool preset = false;
  std::string presets;
  for (double depth : kUltrasoundDepthPresets) {
    preset = preset || std::abs(ultrasound.depth - depth) < 1e-9;
    presets += (presets.empty() ? "" : ", ") + formatNumber(depth);
  }
  if (!preset) {
    check.fail("ultrasound.depth", "must be one of the scanner's depth presets (" + presets + " m), got " +
                                       formatNumber(ultrasound.depth));
  }
  check.within(ultrasound.gain_db, -12.0, 12.0, "ultrasound.gain_db", "dB", "the scanner's gain presets");

  check.fraction(spec.stickers.start, "stickers.start");
  check.fraction(spec.stickers.end, "stickers.end");
  if (!(spec.stickers.end > spec.stickers.start)) {
    check.fail("stickers.end", "must be greater than 'start' (" + formatNumber(spec.stickers.start) + "), got " +
                                   formatNumber(spec.stickers.end));
  }

  const PhantomSensorsSpec& sensors = spec.sensors;
  const std::string sensor_why = "a working sensor";
  check.within(sensors.depth_noise, 0.0, 0.01, "sensors.depth_noise", "m", sensor_why);
  check.within(sensors.ft.force_noise, 0.0, 1.0, "sensors.ft.noise.force", "N", sensor_why);
  check.within(sensors.ft.torque_noise, 0.0, 0.1, "sensors.ft.noise.torque", "N·m", sensor_why);
  check.within(sensors.ft.force_drift, 0.0, 0.1, "sensors.ft.drift.force", "N/√s", sensor_why);
  check.within(sensors.ft.torque_drift, 0.0, 0.01, "sensors.ft.drift.torque", "N·m/√s", sensor_why);
  for (int i = 0; i < 6; ++i) {
    const double limit = i < 3 ? 20.0 : 2.0;
    check.within(sensors.ft.initial_bias[i], -limit, limit, indexPath("sensors.ft.initial_bias", i),
                 i < 3 ? "N" : "N·m", "an F/T sensor's offset after remounting");
  }
  check.within(sensors.ft.bandwidth, 1.0, 500.0, "sensors.ft.bandwidth", "Hz", "up to the 1 kHz loop's Nyquist rate");
  check.within(sensors.joint_torque.noise, 0.0, 1.0, "sensors.joint_torque.noise", "N·m", sensor_why);
  check.within(sensors.joint_torque.estimate_bandwidth, 0.1, 500.0, "sensors.joint_torque.estimate_bandwidth", "Hz",
               "up to the 1 kHz loop's Nyquist rate");
  check.within(sensors.hand_eye_error.translation, 0.0, 0.02, "sensors.hand_eye_error.translation", "m",
               "a hand-eye calibration that was done");
  check.within(sensors.hand_eye_error.rotation_deg, 0.0, 5.0, "sensors.hand_eye_error.rotation_deg", "deg",
               "a hand-eye calibration that was done");

  const PhantomTissueSpec& tissue = spec.tissue;
  check.within(tissue.growth, 0.0, 300.0, "tissue.growth", "1/m", "soft tissue stiffening under indentation");
  if (!(arm.stiffness > tissue.growth * kStiffnessReferenceForce)) {
    check.fail("tissue.growth", "leaves no stiffness at zero indentation: arm.stiffness (" + formatNumber(arm.stiffness) +
                                    " N/m) must exceed growth × " + formatNumber(kStiffnessReferenceForce) + " N = " +
                                    formatNumber(tissue.growth * kStiffnessReferenceForce) + " N/m");
  }
  check.finite(tissue.relaxation.fraction, "tissue.relaxation.fraction");
  if (!(tissue.relaxation.fraction >= 0.0 && tissue.relaxation.fraction <= 0.9)) {
    check.fail("tissue.relaxation.fraction", "must be in [0, 0.9], got " + formatNumber(tissue.relaxation.fraction));
  }
  check.within(tissue.relaxation.time_constant, 0.01, 100.0, "tissue.relaxation.time_constant", "s",
               "soft tissue's stress relaxation");
  check.nonNegative(tissue.variation.along, "tissue.variation.along");
  check.nonNegative(tissue.variation.around, "tissue.variation.around");
  if (!(tissue.variation.along + tissue.variation.around <= 0.8)) {
    check.fail("tissue.variation", "along + around must be at most 0.8 (the stiffness scale stays >= 0.2), got " +
                                       formatNumber(tissue.variation.along + tissue.variation.around));
  }

  const PhantomPlantSpec& plant = spec.plant;
  if (!(plant.friction_compensation >= 0.0 && plant.friction_compensation <= 1.0)) {
    check.fail("plant.friction_compensation",
               "must be a fraction in [0, 1], got " + formatNumber(plant.friction_compensation));
  }
  for (std::size_t j = 0; j < 7; ++j) {
    const std::string inertia_path = indexPath("plant.rotor_inertia", j);
    check.finite(plant.rotor_inertia[j], inertia_path);
    if (!(plant.rotor_inertia[j] >= kMinRotorInertia)) {
      check.fail(inertia_path, "must be at least " + formatNumber(kMinRotorInertia) +
                                   " kg·m² (below it the 1 ms integration of the controller's damping is unstable), got " +
                                   formatNumber(plant.rotor_inertia[j]));
    }
    check.within(plant.rotor_inertia[j], kMinRotorInertia, kMaxRotorInertia, inertia_path, "kg·m²",
                 "a Panda drive's apparent rotor inertia");
    const double torque_limit = kPandaTauMax[j];
    check.within(plant.friction.coulomb[j], 0.0, kMaxFrictionShare * torque_limit,
                 indexPath("plant.friction.coulomb", j), "N·m",
                 "at most " + formatNumber(100.0 * kMaxFrictionShare) + " % of the joint's " + formatNumber(torque_limit) +
                     " N·m torque limit");
    check.within(plant.friction.velocity[j], 0.01, 2.0, indexPath("plant.friction.velocity", j), "rad/s",
                 "a joint friction's smoothing velocity");
    check.within(plant.friction.offset[j], -0.5, 0.5, indexPath("plant.friction.offset", j), "rad/s",
                 "a joint friction's asymmetry");
    check.within(plant.friction.viscous[j], 0.0, kMaxFrictionShare * torque_limit,
                 indexPath("plant.friction.viscous", j), "N·m·s/rad",
                 "a friction that loses at most " + formatNumber(100.0 * kMaxFrictionShare) +
                     " % of the joint's torque limit at 1 rad/s; viscous friction only takes energy out");
    // The world applies the friction explicitly from the previous step's velocity: with slope k at
    // rest (N·m·s/rad) on an inertia of at least the rotor's, the step multiplies a velocity by
    // 1 − k·dt/I, which must stay in [0, 1).
    const double slope = plant.friction.coulomb[j] / plant.friction.velocity[j] + plant.friction.viscous[j];
    const double step_ratio = slope * kSimulationStep / plant.rotor_inertia[j];
    if (!(step_ratio < 1.0)) {
      check.fail(indexPath("plant.friction.coulomb", j),
                 "with velocity " + formatNumber(plant.friction.velocity[j]) + " rad/s and viscous " +
                     formatNumber(plant.friction.viscous[j]) + " N·m·s/rad gives a friction slope of " +
                     formatNumber(slope) + " N·m·s/rad at rest: over the joint's rotor inertia (" +
                     formatNumber(plant.rotor_inertia[j]) + " kg·m²) the 1 ms simulation step would be unstable "
                     "(slope × step / inertia = " + formatNumber(step_ratio) + ", must be below 1)");
    }
  }
  check.finite(plant.payload_error.mass, "plant.payload_error.mass");
  if (!(std::abs(plant.payload_error.mass) <= 0.1)) {
    check.fail("plant.payload_error.mass", "must be within ±0.1 kg, got " + formatNumber(plant.payload_error.mass));
  }
  for (std::size_t i = 0; i < 3; ++i) {
    const std::string com_path = indexPath("plant.payload_error.com", i);
    check.finite(plant.payload_error.com[i], com_path);
    if (!(std::abs(plant.payload_error.com[i]) <= 0.05)) {
      check.fail(com_path, "must be within ±0.05 m, got " + formatNumber(plant.payload_error.com[i]));
    }
  }
}

std::uint64_t sensorNoiseSeed(const PhantomSpec& spec) {
  constexpr std::uint64_t kSensorSeedSalt = 0x73656e736f7273ULL;  // "sensors"
  return spec.sensors.noise_seed != 0 ? spec.sensors.noise_seed : spec.seed ^ kSensorSeedSalt;
}

RobotSimNoise robotSimNoise(const PhantomSpec& spec) {
  const std::uint64_t seed = sensorNoiseSeed(spec);
  if (spec.plant.ideal) return exactSensors(seed);
  RobotSimNoise noise;
  noise.ft = spec.sensors.ft;
  noise.joint_torque = spec.sensors.joint_torque;
  noise.seed = seed;
  return noise;
}

PhantomSpec parsePhantomSpec(const std::string& yaml_text, const std::string& source_name) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::ParserException& error) {
    throw PhantomSpecError(source_name + ": invalid YAML at line " + std::to_string(error.mark.line + 1) +
                           ", column " + std::to_string(error.mark.column + 1) + ": " + error.msg);
  }
  PhantomSpec spec;
  if (root.IsNull()) {
    validatePhantomSpec(spec, source_name);
    return spec;
  }
  if (!root.IsMap()) {
    throw PhantomSpecError(source_name + ": expected a mapping of phantom fields at the top level, got " +
                           describeNode(root));
  }
  const SpecReader reader(source_name);
  try {
    reader.checkMapping(root, "",
                        {"name", "seed", "arm", "vein", "other_veins", "artery", "thrombi", "coupling_loss",
                         "ultrasound", "stickers", "sensors", "tissue", "plant"});
    if (root["name"]) spec.name = reader.text(root["name"], "name");
    if (root["seed"]) spec.seed = reader.unsignedInteger(root["seed"], "seed");
    if (root["arm"]) readArm(reader, root["arm"], "arm", &spec.arm);
    if (root["vein"]) readVein(reader, root["vein"], "vein", false, &spec.vein);
    if (root["other_veins"]) readOtherVeins(reader, root["other_veins"], "other_veins", &spec.other_veins);
    if (root["artery"]) readArtery(reader, root["artery"], "artery", &spec.artery);
    if (root["thrombi"]) readThrombi(reader, root["thrombi"], "thrombi", &spec.thrombi);
    if (root["coupling_loss"]) readCouplingLoss(reader, root["coupling_loss"], "coupling_loss", &spec.coupling_loss);
    if (root["ultrasound"]) readUltrasound(reader, root["ultrasound"], "ultrasound", &spec.ultrasound);
    if (root["stickers"]) readStickers(reader, root["stickers"], "stickers", &spec.stickers);
    if (root["sensors"]) readSensors(reader, root["sensors"], "sensors", &spec.sensors);
    if (root["tissue"]) readTissue(reader, root["tissue"], "tissue", &spec.tissue);
    if (root["plant"]) readPlant(reader, root["plant"], "plant", &spec.plant);
  } catch (const YAML::Exception& error) {
    throw PhantomSpecError(source_name + ": " + error.what());
  }
  validatePhantomSpec(spec, source_name);
  return spec;
}

PhantomSpec loadPhantomSpec(const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  if (!file) throw PhantomSpecError("cannot open phantom spec '" + path + "'");
  std::ostringstream text;
  text << file.rdbuf();
  if (file.bad()) throw PhantomSpecError("cannot read phantom spec '" + path + "'");
  const std::size_t slash = path.find_last_of('/');
  return parsePhantomSpec(text.str(), slash == std::string::npos ? path : path.substr(slash + 1));
}

// ------------------------------------------------------------------ output

std::string toYaml(const PhantomSpec& spec) {
  auto list = [](const auto& values) {
    std::string out = "[";
    for (std::size_t i = 0; i < values.size(); ++i) out += (i ? ", " : "") + exactNumber(values[i]);
    return out + "]";
  };
  const auto quoted = [](const std::string& text) {
    YAML::Emitter emitter;
    emitter << YAML::DoubleQuoted << text;
    return std::string(emitter.c_str());
  };

  const PhantomArmSpec& arm = spec.arm;
  std::ostringstream out;
  out << "name: " << quoted(spec.name) << "\n"
      << "seed: " << spec.seed << "\n"
      << "arm:\n"
      << "  origin: " << list(arm.origin) << "\n"
      << "  yaw_deg: " << exactNumber(arm.yaw_deg) << "\n"
      << "  length: " << exactNumber(arm.length) << "\n"
      << "  radius: " << list(arm.radius) << "\n"
      << "  flatten: " << exactNumber(arm.flatten) << "\n"
      << "  bumps: {count: " << arm.bumps.count << ", amplitude: " << exactNumber(arm.bumps.amplitude)
      << ", width: " << exactNumber(arm.bumps.width) << "}\n"
      << "  stiffness: " << exactNumber(arm.stiffness) << "\n"
      << "  damping: " << exactNumber(arm.damping) << "\n"
      << "vein:\n"
      << "  id: " << quoted(spec.vein.id) << "\n"
      << "  radius: " << exactNumber(spec.vein.radius) << "\n"
      << "  depth: " << list(spec.vein.depth) << "\n"
      << "  lateral: " << list(spec.vein.lateral) << "\n"
      << "  collapse_force: " << exactNumber(spec.vein.collapse_force) << "\n";
  if (spec.other_veins.empty()) {
    out << "other_veins: []\n";
  } else {
    out << "other_veins:\n";
    for (const PhantomVeinSpec& vein : spec.other_veins) {
      out << "  - id: " << quoted(vein.id) << "\n"
          << "    radius: " << exactNumber(vein.radius) << "\n"
          << "    depth: " << list(vein.depth) << "\n"
          << "    lateral: " << list(vein.lateral) << "\n"
          << "    collapse_force: " << exactNumber(vein.collapse_force) << "\n"
          << "    from: " << exactNumber(vein.from) << "\n"
          << "    to: " << exactNumber(vein.to) << "\n";
      if (!vein.merge_into.empty()) {
        out << "    merge_into: " << quoted(vein.merge_into) << "\n"
            << "    merge_length: " << exactNumber(vein.merge_length) << "\n";
      }
    }
  }
  const PhantomArterySpec& artery = spec.artery;
  out << "artery: {radius: " << exactNumber(artery.radius)
      << ", lateral_from_vein: " << exactNumber(artery.lateral_from_vein)
      << ", depth_from_vein: " << exactNumber(artery.depth_from_vein) << ", pulse: " << exactNumber(artery.pulse)
      << ", heart_rate_bpm: " << exactNumber(artery.heart_rate_bpm)
      << ", collapse_force: " << exactNumber(artery.collapse_force) << "}\n";
  if (spec.thrombi.empty()) {
    out << "thrombi: []\n";
  } else {
    out << "thrombi:\n";
    for (const PhantomThrombusSpec& thrombus : spec.thrombi) {
      out << "  - {from: " << exactNumber(thrombus.from) << ", to: " << exactNumber(thrombus.to)
          << ", residual_open: " << exactNumber(thrombus.residual_open)
          << ", compliance: " << exactNumber(thrombus.compliance);
      if (!thrombus.vein.empty()) out << ", vein: " << quoted(thrombus.vein);
      out << "}\n";
    }
  }
  if (spec.coupling_loss.empty()) {
    out << "coupling_loss: []\n";
  } else {
    out << "coupling_loss:\n";
    for (const PhantomCouplingLossSpec& patch : spec.coupling_loss) {
      out << "  - {from: " << exactNumber(patch.from) << ", to: " << exactNumber(patch.to)
          << ", lateral: " << list(patch.lateral) << ", gap: " << exactNumber(patch.gap) << "}\n";
    }
  }
  out << "ultrasound: {depth: " << exactNumber(spec.ultrasound.depth)
      << ", gain_db: " << exactNumber(spec.ultrasound.gain_db) << "}\n";
  out << "stickers: {start: " << exactNumber(spec.stickers.start) << ", end: " << exactNumber(spec.stickers.end)
      << "}\n"
      << "sensors:\n"
      << "  noise_seed: " << spec.sensors.noise_seed << "\n"
      << "  depth_noise: " << exactNumber(spec.sensors.depth_noise) << "\n";
  const FtSensorNoise& ft = spec.sensors.ft;
  const std::array<double, 6> initial_bias{ft.initial_bias[0], ft.initial_bias[1], ft.initial_bias[2],
                                           ft.initial_bias[3], ft.initial_bias[4], ft.initial_bias[5]};
  out << "  ft:\n"
      << "    noise: {force: " << exactNumber(ft.force_noise) << ", torque: " << exactNumber(ft.torque_noise) << "}\n"
      << "    drift: {force: " << exactNumber(ft.force_drift) << ", torque: " << exactNumber(ft.torque_drift) << "}\n"
      << "    initial_bias: " << list(initial_bias) << "\n"
      << "    bandwidth: " << exactNumber(ft.bandwidth) << "\n"
      << "  joint_torque: {noise: " << exactNumber(spec.sensors.joint_torque.noise)
      << ", estimate_bandwidth: " << exactNumber(spec.sensors.joint_torque.estimate_bandwidth) << "}\n"
      << "  hand_eye_error: {translation: " << exactNumber(spec.sensors.hand_eye_error.translation)
      << ", rotation_deg: " << exactNumber(spec.sensors.hand_eye_error.rotation_deg) << "}\n";
  const PhantomTissueSpec& tissue = spec.tissue;
  out << "tissue:\n"
      << "  growth: " << exactNumber(tissue.growth) << "\n"
      << "  relaxation: {fraction: " << exactNumber(tissue.relaxation.fraction)
      << ", time_constant: " << exactNumber(tissue.relaxation.time_constant) << "}\n"
      << "  variation: {along: " << exactNumber(tissue.variation.along)
      << ", around: " << exactNumber(tissue.variation.around) << "}\n";
  const PhantomPlantSpec& plant = spec.plant;
  out << "plant:\n"
      << "  ideal: " << (plant.ideal ? "true" : "false") << "\n"
      << "  friction:\n"
      << "    coulomb: " << list(plant.friction.coulomb) << "\n"
      << "    velocity: " << list(plant.friction.velocity) << "\n"
      << "    offset: " << list(plant.friction.offset) << "\n"
      << "    viscous: " << list(plant.friction.viscous) << "\n"
      << "  friction_compensation: " << exactNumber(plant.friction_compensation) << "\n"
      << "  rotor_inertia: " << list(plant.rotor_inertia) << "\n"
      << "  payload_error: {mass: " << exactNumber(plant.payload_error.mass)
      << ", com: " << list(plant.payload_error.com) << "}\n";
  return out.str();
}

// ------------------------------------------------------------------ equality

bool operator==(const PhantomBumpsSpec& a, const PhantomBumpsSpec& b) {
  return a.count == b.count && a.amplitude == b.amplitude && a.width == b.width;
}
bool operator==(const PhantomArmSpec& a, const PhantomArmSpec& b) {
  return a.origin == b.origin && a.yaw_deg == b.yaw_deg && a.length == b.length && a.radius == b.radius &&
         a.flatten == b.flatten && a.bumps == b.bumps && a.stiffness == b.stiffness && a.damping == b.damping;
}
bool operator==(const PhantomVeinSpec& a, const PhantomVeinSpec& b) {
  return a.id == b.id && a.radius == b.radius && a.depth == b.depth && a.lateral == b.lateral &&
         a.collapse_force == b.collapse_force && a.from == b.from && a.to == b.to && a.merge_into == b.merge_into &&
         a.merge_length == b.merge_length;
}
bool operator==(const PhantomArterySpec& a, const PhantomArterySpec& b) {
  return a.radius == b.radius && a.lateral_from_vein == b.lateral_from_vein && a.depth_from_vein == b.depth_from_vein &&
         a.pulse == b.pulse && a.heart_rate_bpm == b.heart_rate_bpm && a.collapse_force == b.collapse_force;
}
bool operator==(const PhantomThrombusSpec& a, const PhantomThrombusSpec& b) {
  return a.from == b.from && a.to == b.to && a.residual_open == b.residual_open && a.compliance == b.compliance &&
         a.vein == b.vein;
}
bool operator==(const PhantomCouplingLossSpec& a, const PhantomCouplingLossSpec& b) {
  return a.from == b.from && a.to == b.to && a.lateral == b.lateral && a.gap == b.gap;
}
bool operator==(const PhantomUltrasoundSpec& a, const PhantomUltrasoundSpec& b) {
  return a.depth == b.depth && a.gain_db == b.gain_db;
}
bool operator==(const PhantomStickersSpec& a, const PhantomStickersSpec& b) {
  return a.start == b.start && a.end == b.end;
}
bool operator==(const PhantomHandEyeErrorSpec& a, const PhantomHandEyeErrorSpec& b) {
  return a.translation == b.translation && a.rotation_deg == b.rotation_deg;
}
bool operator==(const PhantomSensorsSpec& a, const PhantomSensorsSpec& b) {
  const FtSensorNoise& fa = a.ft;
  const FtSensorNoise& fb = b.ft;
  return a.noise_seed == b.noise_seed && a.depth_noise == b.depth_noise && fa.force_noise == fb.force_noise &&
         fa.torque_noise == fb.torque_noise &&
         fa.force_drift == fb.force_drift && fa.torque_drift == fb.torque_drift &&
         fa.initial_bias == fb.initial_bias && fa.bandwidth == fb.bandwidth &&
         a.joint_torque.noise == b.joint_torque.noise &&
         a.joint_torque.estimate_bandwidth == b.joint_torque.estimate_bandwidth && a.hand_eye_error == b.hand_eye_error;
}
bool operator==(const PhantomTissueSpec& a, const PhantomTissueSpec& b) {
  return a.growth == b.growth && a.relaxation.fraction == b.relaxation.fraction &&
         a.relaxation.time_constant == b.relaxation.time_constant && a.variation.along == b.variation.along &&
         a.variation.around == b.variation.around;
}
bool operator==(const PhantomPlantSpec& a, const PhantomPlantSpec& b) {
  return a.ideal == b.ideal && a.friction.coulomb == b.friction.coulomb && a.friction.velocity == b.friction.velocity &&
         a.friction.offset == b.friction.offset && a.friction.viscous == b.friction.viscous &&
         a.friction_compensation == b.friction_compensation && a.rotor_inertia == b.rotor_inertia && a.payload_error.mass == b.payload_error.mass &&
         a.payload_error.com == b.payload_error.com;
}
bool operator==(const PhantomSpec& a, const PhantomSpec& b) {
  return a.name == b.name && a.seed == b.seed && a.arm == b.arm && a.vein == b.vein &&
         a.other_veins == b.other_veins && a.artery == b.artery && a.thrombi == b.thrombi &&
         a.coupling_loss == b.coupling_loss && a.ultrasound == b.ultrasound && a.stickers == b.stickers &&
         a.sensors == b.sensors && a.tissue == b.tissue && a.plant == b.plant;
}

}  // namespace robdvt
