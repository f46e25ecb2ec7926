// Phantom specification: the YAML file models/phantoms/*.yaml (docs/design.md "Phantom spec"), parsed
// and validated once at start-up.
//
// Units are SI (m, N, N/m, N·s/m, kg, kg·m², rad/s) except where the name says otherwise
// (`yaw_deg`, `rotation_deg`). Positions are in the robot base frame B; positions along the arm
// (`thrombi`, `stickers`) are fractions of the arm's length from its proximal end, in [0, 1].
//
// Besides the patient, the spec holds the facts of the simulated plant that the controller does
// not know (`plant:` robot, `sensors:` sensor errors, `tissue:` tissue mechanics), with realistic
// defaults; `plant.ideal: true` turns all of them off (PhantomPlantSpec).
//
// Every field is optional: a default-constructed PhantomSpec holds the docs/design.md values, and a field
// missing from the YAML keeps its default. Exceptions: each entry of `thrombi` and of
// `coupling_loss` must give `from` and `to` (neither is meaningless without an extent); each entry
// of `other_veins` must give its `id`, `depth` and `lateral`.
//
// Anatomy: the target vein `vein`, `other_veins` beside it (paired veins either side of the
// artery, a vein merging into another, deep veins), the artery beside the target vein, thrombi in
// any vein, skin patches without gel (`coupling_loss`), and the scanner's presets (`ultrasound`).
//
// Not real-time safe (parsing allocates and throws); call at start-up only.
#pragma once

#include <array>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "robdvt/sim/sim_noise.h"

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
  double stiffness = 1500.0;                      // N/m, tangent normal stiffness of the relaxed
                                                  // tissue at kStiffnessReferenceForce (6 N), arm average
  double damping = 30.0;                          // N·s/m, normal contact damping (Kelvin–Voigt dashpot)
};

// One vein. The target vein (`vein:`, the one the scan path follows) spans the whole arm; every
// other vein (`other_veins:`) exists over [from, to] of the arm and may part from another vein:
// with `merge_into` set, at t = from its centre line and radius are that vein's (the two are one
// lumen there) and over the next `merge_length` (fraction of the arm) they blend into its own
// (smoothstep weight), so two veins merge (or fork) in a short segment.
struct PhantomVeinSpec {
  std::string id = "vein";                                 // unique name, [A-Za-z0-9_-]
  double radius = 0.003;                                   // m, lumen radius at rest
  std::vector<double> depth{0.014, 0.012, 0.018};          // m below the skin, control points over t in [0, 1]
  std::vector<double> lateral{-0.010, 0.006, 0.012};       // m from the ridge line along n = z × axis
  double collapse_force = 4.0;                             // N of probe force that closes a healthy lumen
  double from = 0.0;                                       // fraction of the arm where it starts (other veins)
  double to = 1.0;                                         // fraction where it ends, > from
  std::string merge_into;                                  // id of the vein it parts from at `from`; "" none
  double merge_length = 0.0;                               // fraction of the arm over which it parts, > 0 with merge_into
};

// The artery runs beside the target vein. It pulses: radius R·(1 + pulse·sin(2π·rate·τ + φ)) at
// time τ (φ from the seed), and deforms little under the probe: its section flattens by
// c = min(kArteryMaxFlattening, f·w/collapse_force) (f the probe force, w the pressure ratio at the
// artery, as for a vein).
struct PhantomArterySpec {
  double radius = 0.0022;             // m, mean radius
  double lateral_from_vein = 0.008;   // m along n = z × axis, from the target vein's centre
  double depth_from_vein = 0.004;     // m, deeper (more negative z) than the target vein's centre
  double pulse = 0.07;                // relative radius amplitude of the pulse, [0, 0.15]
  double heart_rate_bpm = 72.0;       // beats per minute, [40, 180]
  double collapse_force = 60.0;       // N, [20, 1000]: ≫ a vein's (an artery barely flattens)
};
inline constexpr double kArteryMaxFlattening = 0.3;

// A thrombus in one vein. Under full compression the thrombosed section keeps at least
// (1 − compliance)·residual_open of its rest area: the clot fills residual_open of it and yields
// by `compliance` over twice the vein's collapse force (ultrasound_simulator.h). compliance 0: a
// rigid clot (the vein closes down onto it); 1: a soft one that lets the lumen close at last.
struct PhantomThrombusSpec {
  double from = 0.55;           // fraction of arm length where the clot starts
  double to = 0.70;             // fraction where it ends, > from
  double residual_open = 0.8;   // section fraction the clot keeps open under compression, in [0, 1]
  double compliance = 0.0;      // fraction by which the clot yields under full compression, in [0, 1]
  std::string vein;             // id of the vein it is in; "" = the target vein
};

// A patch of skin without gel: under it the probe face couples only where it presses the skin in
// by more than `gap` (the air film it must squeeze out); elsewhere the gel couples any face–skin
// gap up to UltrasoundSimulator::kMaxGelGap. Its columns of the image are an acoustic shadow
// (reverberations of the face) that grows or shrinks with the contact.
struct PhantomCouplingLossSpec {
  double from = 0.4;                          // fraction of the arm where the patch starts
  double to = 0.5;                            // fraction where it ends, > from
  std::array<double, 2> lateral{0.0, 0.05};   // m from the ridge along n: the patch's side edges
  double gap = 0.002;                         // m of indentation the face needs there to couple
};

// The ultrasound scanner's presets: imaging depth (one of kUltrasoundDepthPresets) and gain.
struct PhantomUltrasoundSpec {
  double depth = 0.055;   // m, D_img of the image (rows span it)
  double gain_db = 0.0;   // dB, added to the image's overall gain, [-12, 12]
};
inline constexpr std::array<double, 4> kUltrasoundDepthPresets{0.04, 0.055, 0.07, 0.08};

struct PhantomStickersSpec {
  double start = 0.08;   // fraction of arm length of the red (start) sticker
  double end = 0.92;     // fraction of the green (end) sticker, > start
};

struct PhantomHandEyeErrorSpec {
  double translation = 0.002;   // m, error of the hand-eye calibration the pipeline uses
  double rotation_deg = 0.5;    // deg
};

struct PhantomSensorsSpec {
  // The sensor-noise streams (F/T, joint torques, RGBD depth): 0 derives them from the phantom
  // `seed`; another value gives the same patient with other sensor noise (repeat exams).
  std::uint64_t noise_seed = 0;
  double depth_noise = 0.001;   // m, RGBD depth noise (1σ)
  FtSensorNoise ft;             // F/T sensor: noise, drifting bias, bandwidth (sim_noise.h)
  JointTorqueNoise joint_torque;  // joint torque sensors and the tau_ext_hat filter
  PhantomHandEyeErrorSpec hand_eye_error;
};

// Tissue mechanics under the probe (robdvt/sim/tissue_contact.h has the law and its derivation).
// Elastic part: tangent stiffness k(δ) = s·k0·exp(growth·δ) at indentation δ, with k0 chosen so
// that the arm-average (s = 1) tangent at kStiffnessReferenceForce is arm.stiffness; s is the
// local stiffness scale (variation). Viscoelastic part (quasi-linear, one relaxation time): at
// constant indentation the force relaxes by `fraction` of its instantaneous value with
// `time_constant`; arm.stiffness is the relaxed (long-term) tangent.
struct PhantomRelaxationSpec {
  double fraction = 0.2;        // share of the instantaneous force that relaxes away, [0, 0.9]
  double time_constant = 1.0;   // s, > 0
};

// Local stiffness scale s = 1 + along·A(t) + around·B(v), A and B smooth zero-mean functions with
// peak |·| ≤ 1 drawn from the phantom seed: t the fraction along the arm, v the lateral position
// over the arm's radius (Phantom::stiffnessScale). along + around ≤ 0.8 keeps s ≥ 0.2.
struct PhantomStiffnessVariationSpec {
  double along = 0.15;    // relative peak amplitude along the arm
  double around = 0.10;   // relative peak amplitude around the arm (across its section)
};

struct PhantomTissueSpec {
  double growth = 60.0;   // 1/m, exponential stiffening; 0 = a linear spring
  PhantomRelaxationSpec relaxation;
  PhantomStiffnessVariationSpec variation;
};

// Force at which arm.stiffness is the tangent stiffness, N.
inline constexpr double kStiffnessReferenceForce = 6.0;

// Joint friction of the simulated Panda, acting on the link side of its joint torque sensors (so
// the measured tau_J, and with it tau_ext_hat, sees it). Per joint j, the torque the motion loses:
//   tau_f(dq) = coulomb·[tanh((dq + offset)/velocity) − tanh(offset/velocity)] + viscous·dq.
// The tanh part is exactly the sigmoid model Gaz et al. (IEEE RA-L 2019) identified on a real
// Panda, phi1/(1 + exp(−phi2 (dq + phi3))) − phi1/(1 + exp(−phi2 phi3)), with coulomb = phi1/2,
// velocity = 2/phi2, offset = phi3: a smoothed Coulomb friction of 0.15–0.64 N·m whose slope at
// rest (coulomb/velocity, 0.7–2.0 N·m·s/rad) is the viscous friction at exam speeds. Gaz et al.
// fit no separate linear term: `viscous` defaults to 0.
struct PhantomFrictionSpec {
  std::array<double, 7> coulomb{0.273075, 0.43612, 0.32034, 0.6397, 0.41952, 0.151505, 0.282445};  // N·m
  std::array<double, 7> velocity{0.3908, 0.2206, 0.1973, 0.3578, 0.2396, 0.1167, 0.1935};  // rad/s, > 0
  std::array<double, 7> offset{0.039533, 0.025882, -0.04607, 0.036194, 0.026226, -0.021047, 0.0035526};  // rad/s
  std::array<double, 7> viscous{0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0};  // N·m·s/rad, ≥ 0
};

// The simulated probe (everything on the F/T sensor) minus what the controller believes
// (config/controller.yaml `payload:`, = the URDF's tool): true mass = nominal + mass, true centre
// of mass (in S) = nominal + com. Only the world's probe body changes; the URDF stays nominal.
struct PhantomPayloadErrorSpec {
  double mass = 0.005;                            // kg, |mass| ≤ 0.1
  std::array<double, 3> com{0.002, -0.002, 0.004};  // m in S, each |·| ≤ 0.05
};

// Physically plausible ranges of the spec's fields: validatePhantomSpec refuses a value outside
// them with an error naming the field, the range and what bounds it. Beyond these: the arm's two
// ends within kRobotReach of the base (horizontally), and each joint's friction slope at rest
// (coulomb / velocity + viscous) below rotor_inertia / kSimulationStep (the world applies friction
// explicitly from the previous step's velocity; a steeper slope makes the step unstable).
inline constexpr std::array<double, 3> kArmOriginMin{0.2, -0.6, -0.2};  // m, B
inline constexpr std::array<double, 3> kArmOriginMax{0.85, 0.6, 0.5};   // m, B
inline constexpr double kRobotReach = 0.855;           // m, the Panda's maximum reach
inline constexpr double kArmLengthMin = 0.1;           // m
inline constexpr double kArmLengthMax = 0.6;           // m
inline constexpr double kArmRadiusMin = 0.015;         // m
inline constexpr double kArmRadiusMax = 0.1;           // m
inline constexpr double kArmFlattenMin = 0.5;
inline constexpr int kMaxBumps = 1000;
inline constexpr double kTissueStiffnessMin = 100.0;   // N/m
inline constexpr double kTissueStiffnessMax = 20000.0; // N/m
inline constexpr double kVeinRadiusMin = 0.0015;       // m
inline constexpr double kVeinRadiusMax = 0.005;        // m
inline constexpr double kCollapseForceMin = 0.5;       // N
inline constexpr double kCollapseForceMax = 14.0;      // N, below the exam's 15 N force ceiling
inline constexpr double kArteryRadiusMin = 0.001;      // m
inline constexpr double kArteryRadiusMax = 0.006;      // m
inline constexpr double kArteryOffsetMax = 0.04;       // m, |lateral_from_vein|, |depth_from_vein|
inline constexpr double kMinVeinExtent = 0.05;         // fraction of the arm an other vein runs at least
inline constexpr std::size_t kMaxVeinControlPoints = 32;  // per vein (a tortuous course needs ~10)
inline constexpr double kMaxFrictionShare = 0.05;      // joint friction ≤ 5 % of kPandaTauMax
inline constexpr double kMaxRotorInertia = 1.0;        // kg·m²
inline constexpr double kSimulationStep = 0.001;       // s, the world's step (models/panda/panda.xml)

// Smallest rotor inertia per joint, kg·m²: the 1 ms semi-implicit Euler step integrates the
// contact mode's damping about the probe axis (15 N·m·s/rad, on joint 7 alone, whose link inertia
// is 0.005 kg·m²) stably for D·dt/(I + B) < 2; B ≥ 0.01 keeps the ratio below 1
// (tests/cpp/test_plant_robot.cpp).
inline constexpr double kMinRotorInertia = 0.01;

// What the simulated Panda has and the controller's model (models/panda/panda.urdf, Gaz et al.
// inertias) lacks. rotor_inertia is the apparent rotor inertia per joint (MuJoCo armature) seen
// through Franka's torque interface: the torque command drives rotor and link together and the
// link-side torque sensor does not see the rotor. Franka publishes the reflected inertia of its
// FR3 drives (0.6057, 0.4625, 0.2055 kg·m² for joints 1–2, 3–4, 5–7); its joint torque loop
// feeds the link-side torque back, which divides the apparent motor inertia by 1 + K_T
// (Albu-Schäffer, Ott, Hirzinger, IJRR 2007). Franka does not publish K_T: the default assumes
// K_T = 3, a quarter of the reflected inertia.
// ideal: true restores the plant the controller models: no friction, no payload error, the
// MJCF's numerical armature and damping only (models/panda/generate_panda_models.py), exact
// sensors (sensors.ft, sensors.joint_torque; the RGBD camera keeps its noise) and a linear,
// uniform, purely elastic tissue of arm.stiffness (tissue: ignored). With ideal: true the other
// plant fields are kept (and written back by toYaml) but unused.
// friction_compensation: the fraction of that friction the robot's own torque interface removes.
// Franka adds its friction model to every torque command as it adds gravity (libfranka's
// franka::Torques are "desired torques without gravity and friction"), and its tau_ext_hat is
// measured torque against that same model; what its model misses acts on the link as friction
// the controller does not know. Franka does not publish its model's accuracy: 0.8 (a 20 %
// residual) is an assumption.
struct PhantomPlantSpec {
  bool ideal = false;
  PhantomFrictionSpec friction;
  double friction_compensation = 0.8;  // in [0, 1]
  std::array<double, 7> rotor_inertia{0.1514, 0.1514, 0.1156, 0.1156, 0.0514, 0.0514, 0.0514};  // kg·m²
  PhantomPayloadErrorSpec payload_error;
};

struct PhantomSpec {
  std::string name = "default-arm";
  std::uint64_t seed = 7;   // all randomness (bumps, stiffness map, speckle, noise) derives from it
  PhantomArmSpec arm;
  PhantomVeinSpec vein;                       // the target vein
  std::vector<PhantomVeinSpec> other_veins;   // paired, merging, deep veins beside it
  PhantomArterySpec artery;
  std::vector<PhantomThrombusSpec> thrombi{PhantomThrombusSpec{}};
  std::vector<PhantomCouplingLossSpec> coupling_loss;
  PhantomUltrasoundSpec ultrasound;
  PhantomStickersSpec stickers;
  PhantomSensorsSpec sensors;
  PhantomTissueSpec tissue;
  PhantomPlantSpec plant;
};

// The simulated robot's sensor errors this spec gives (exact sensors when plant.ideal), their
// random stream seeded from `seed`.
// The seed of the sensor-noise streams: sensors.noise_seed, else one derived from `seed`.
std::uint64_t sensorNoiseSeed(const PhantomSpec& spec);
RobotSimNoise robotSimNoise(const PhantomSpec& spec);

bool operator==(const PhantomBumpsSpec& a, const PhantomBumpsSpec& b);
bool operator==(const PhantomArmSpec& a, const PhantomArmSpec& b);
bool operator==(const PhantomVeinSpec& a, const PhantomVeinSpec& b);
bool operator==(const PhantomArterySpec& a, const PhantomArterySpec& b);
bool operator==(const PhantomThrombusSpec& a, const PhantomThrombusSpec& b);
bool operator==(const PhantomCouplingLossSpec& a, const PhantomCouplingLossSpec& b);
bool operator==(const PhantomUltrasoundSpec& a, const PhantomUltrasoundSpec& b);
bool operator==(const PhantomStickersSpec& a, const PhantomStickersSpec& b);
bool operator==(const PhantomHandEyeErrorSpec& a, const PhantomHandEyeErrorSpec& b);
bool operator==(const PhantomSensorsSpec& a, const PhantomSensorsSpec& b);
bool operator==(const PhantomTissueSpec& a, const PhantomTissueSpec& b);
bool operator==(const PhantomPlantSpec& a, const PhantomPlantSpec& b);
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
