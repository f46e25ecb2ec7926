// Phantom specification: the YAML file models/phantoms/*.yaml (DESIGN.md "Phantom spec"), parsed
// and validated once at start-up.
//
// Units are SI (m, N, N/m, N·s/m) except where the name says otherwise (`yaw_deg`,
// `rotation_deg`). Positions are in the robot base frame B; positions along the arm (`thrombi`,
// `stickers`) are fractions of the arm's length from its proximal end, in [0, 1].
//
// Every field is optional: a default-constructed PhantomSpec holds the DESIGN.md values, and a field
// missing from the YAML keeps its default. Exception: each entry of `thrombi` must give `from` and
// `to` (a clot without an extent is meaningless); its `residual_open` defaults to 0.8.
//
// Not real-time safe (parsing allocates and throws); call at start-up only.
#pragma once

#include <array>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace robdvt {

// Raised for every problem with a spec: unreadable file, YAML syntax, unknown field, wrong type,
// impossible value. The message names the source and the full field path, e.g.
//   default.yaml: field 'arm.radius': expected a list of 2 positive numbers, got 3 items
class PhantomSpecError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct PhantomBumpsSpec {
  int count = 12;             // number of Gaussian bumps on the arm's upper surface, >= 0
  double amplitude = 0.003;   // m, peak height of the largest bump (each is seeded in [0.5, 1]·amplitude)
  double width = 0.02;        // m, Gaussian standard deviation (1σ) of each bump, in the table plane
};

struct PhantomArmSpec {
  std::array<double, 3> origin{0.50, -0.18, 0.0};  // m, B frame: proximal end on the table (z = table top)
  double yaw_deg = 90.0;                          // deg, long axis direction in the B xy-plane
  double length = 0.34;                           // m, proximal to distal end of the cylindrical part
  std::array<double, 2> radius{0.045, 0.038};     // m, horizontal semi-axis, proximal and distal
  double flatten = 0.85;                          // vertical / horizontal semi-axis, in (0, 1]
  PhantomBumpsSpec bumps;
  double stiffness = 1500.0;                      // N/m, normal contact stiffness k_e
  double damping = 30.0;                          // N·s/m, normal contact damping
};

struct PhantomVeinSpec {
  double radius = 0.003;                                   // m, lumen radius at rest
  std::vector<double> depth{0.014, 0.012, 0.018};          // m below the skin, control points over t in [0, 1]
  std::vector<double> lateral{-0.010, 0.006, 0.012};       // m from the ridge line along n = z × axis
  double collapse_force = 4.0;                             // N of probe force that closes a healthy lumen
};

struct PhantomArterySpec {
  double radius = 0.0022;             // m
  double lateral_from_vein = 0.008;   // m along n = z × axis, from the vein centre
  double depth_from_vein = 0.004;     // m, deeper (more negative z) than the vein centre
};

struct PhantomThrombusSpec {
  double from = 0.55;           // fraction of arm length where the clot starts
  double to = 0.70;             // fraction where it ends, > from
  double residual_open = 0.8;   // lumen fraction left open under full compression, in [0, 1]
};

struct PhantomStickersSpec {
  double start = 0.08;   // fraction of arm length of the red (start) sticker
  double end = 0.92;     // fraction of the green (end) sticker, > start
};

struct PhantomHandEyeErrorSpec {
  double translation = 0.002;   // m, error of the hand-eye calibration the pipeline uses
  double rotation_deg = 0.5;    // deg
};

struct PhantomSensorsSpec {
  double depth_noise = 0.001;   // m, RGBD depth noise (1σ)
  double ft_noise = 0.02;       // N, F/T noise (1σ)
  PhantomHandEyeErrorSpec hand_eye_error;
};

struct PhantomSpec {
  std::string name = "default-arm";
  std::uint64_t seed = 7;   // all randomness (bumps, speckle, noise) derives from it
  PhantomArmSpec arm;
  PhantomVeinSpec vein;
  PhantomArterySpec artery;
  std::vector<PhantomThrombusSpec> thrombi{PhantomThrombusSpec{}};
  PhantomStickersSpec stickers;
  PhantomSensorsSpec sensors;
};

bool operator==(const PhantomBumpsSpec& a, const PhantomBumpsSpec& b);
bool operator==(const PhantomArmSpec& a, const PhantomArmSpec& b);
bool operator==(const PhantomVeinSpec& a, const PhantomVeinSpec& b);
bool operator==(const PhantomArterySpec& a, const PhantomArterySpec& b);
bool operator==(const PhantomThrombusSpec& a, const PhantomThrombusSpec& b);
bool operator==(const PhantomStickersSpec& a, const PhantomStickersSpec& b);
bool operator==(const PhantomHandEyeErrorSpec& a, const PhantomHandEyeErrorSpec& b);
bool operator==(const PhantomSensorsSpec& a, const PhantomSensorsSpec& b);
bool operator==(const PhantomSpec& a, const PhantomSpec& b);
inline bool operator!=(const PhantomSpec& a, const PhantomSpec& b) { return !(a == b); }

// Parses and validates YAML text; `source_name` (usually the file name) prefixes every message.
PhantomSpec parsePhantomSpec(const std::string& yaml_text, const std::string& source_name);

// Reads, parses and validates a spec file; errors name the file's base name, a missing or
// unreadable file names the full path.
PhantomSpec loadPhantomSpec(const std::string& path);

// Checks the cross-field and range rules on an already-built spec (parsePhantomSpec calls it).
void validatePhantomSpec(const PhantomSpec& spec, const std::string& source_name);

// Every field, in the file layout, with round-trip precision: parsePhantomSpec(toYaml(s)) == s.
std::string toYaml(const PhantomSpec& spec);

}  // namespace robdvt
