// The arm phantom's analytic geometry and ground-truth anatomy, built from a PhantomSpec.
//
// Frames and units: every position is in the robot base frame B, in metres. The table top is the
// plane z = arm.origin.z. The arm lies on it along the unit axis a = (cos yaw, sin yaw, 0) from
// `origin`; n = z × a is the lateral direction (u > 0 is on the left of a). A position along the arm
// is the fraction t = (p − origin)·a / length (t = 0 proximal end, t = 1 distal end).
//
// Surface model (C1 everywhere, the table included):
//   * Cross-section at fraction t: an ellipse with horizontal semi-axis r(t) (linear taper from
//     radius[0] to radius[1]) and vertical semi-axis flatten·r(t), i.e. skin height
//     flatten·r·sqrt(1 − (u/r)²) above the table, except near the table where a circular fillet of
//     radius kFilletRatio·flatten·r, tangent to the ellipse and to the table, replaces the vertical
//     edge (so the arm's footprint reaches slightly beyond |u| = r).
//   * Ends: beyond t = 0 and t = 1 a (nearly) half-ellipsoidal cap of length kCapRatio·r(end)
//     closes the arm, with the same profile and fillet (the radius keeps its taper slope, so the
//     join is C1).
//   * Bumps: `count` isotropic Gaussian bumps, width = standard deviation σ (1σ, not FWHM), seeded
//     centres at t ∈ [0, 1], u ∈ [−0.5, 0.5]·r(t), amplitudes seeded in [0.5, 1]·amplitude. They are
//     multiplied by the arm's normalised profile height (1 on the ridge, 0 at the table), so they
//     sit on the arm's upper surface and the table stays flat.
//   * The ridge line is u = 0 (the top of the undisturbed cross-section); stickers sit on it.
//
// Anatomy: veins are indexed k = 0 (the target vein, spec.vein, which the oracle path follows)
// to veinCount() − 1 (spec.other_veins in order). Vein k's centre at fraction t lies at lateral
// offset lateral_k(t) from the ridge and depth_k(t) vertically below the skin (bumps included) at
// that plan position; depth and lateral are natural cubic splines (C2) through control points
// spread evenly over t ∈ [0, 1]. A vein that merges into vein m (PhantomVeinSpec) blends its
// depth, lateral and radius from m's at t = from to its own over merge_length (smoothstep
// weight). Vein k exists for t in [from_k, to_k] (the target vein everywhere). The artery centre is
// the target vein's centre + lateral_from_vein·n − depth_from_vein·z; its radius pulses in time
// (arteryRadiusAt). Anatomy queries clamp t to [0, 1]. The constructor refuses (PhantomSpecError)
// vessels closer than kVesselClearance wall to wall anywhere along the arm, except a merging vein
// and its parent over the merge.
//
// Frames: every anatomy query is in the phantom's own frame A, which is B while the patient holds
// still (arm.origin and yaw_deg place the arm in it); the moving patient's pose T_B_A is
// patient_motion.h's. A consumer that meets the phantom from a pose in B converts that pose into
// A in one place (TissueContact::compute, UltrasoundSimulator::simulate).
//
// Tissue stiffness map (PhantomStiffnessVariationSpec): scale s(t, v) = 1 + along·A(t) + around·B(v)
// with t the fraction along the arm (clamped to [0, 1]) and v = u / r(t) the lateral position over
// the local radius (clamped to [−1, 1]);
//   A(t) = Σ_{k=1..3} a_k cos(2π k t + φ_k) / Σ a_k,   B(v) = Σ_{k=1..2} b_k cos(π k v + ψ_k) / Σ b_k,
// a_k, b_k seeded in [0.5, 1]/k, phases in [0, 2π): smooth, |A|, |B| ≤ 1, whole periods, so the
// mean of s over t ∈ [0, 1] and v ∈ [−1, 1] is exactly 1 (arm.stiffness is the arm's average).
// s = 1 when plant.ideal.
//
// Randomness: the bumps, from std::mt19937_64(seed ^ kBumpSeedSalt), and the stiffness map, from
// std::mt19937_64(seed ^ kStiffnessSeedSalt), with uniform doubles built by hand from the top 53
// bits, so results do not depend on the standard library.
//
// Real-time safety: construction (and fromFile/fromYaml), oraclePath(), heightfield() and
// writeHeightfieldFile() allocate and may throw. Every other member function is real-time safe:
// no allocation, no exception, no lock, bounded time (cost ~ bumps.count exponentials per surface
// query: height + normal take ~0.4 µs with 12 bumps).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "robdvt/sim/phantom_spec.h"

namespace robdvt {

// Skin points right above the true vein centre line, between the two stickers (benchmarks/tests only).
struct OraclePath {
  std::vector<Eigen::Vector3d> points;  // B frame, on the skin
  std::vector<Eigen::Vector3d> axes;    // unit probe axis z_P = −surface normal (into the skin)
  std::vector<double> s;                // normalised arc length of the polyline, s[0] = 0, s.back() = 1
  std::vector<double> vein_t;           // fraction t of the vein centre each point lies above
  double max_residual = 0.0;            // m, largest distance from a vein centre to its probe axis line
};

// What a MuJoCo 2.2 <hfield> needs. Layout (verified with mj_ray in tests/cpp/test_phantom.cpp):
// data is row-major, element r·ncol + c is the node at
//   x = center.x − size[0] + c·cell_size,   y = center.y − size[1] + r·cell_size,
// i.e. rows go along +y, columns along +x, element 0 is the (−x, −y) corner. Place the hfield geom
// at (center.x, center.y, base_z) with identity orientation; node elevation = data·size[2].
struct HeightfieldGrid {
  Eigen::Vector2d center = Eigen::Vector2d::Zero();  // m, B frame
  double base_z = 0.0;                               // m, B-frame z of elevation 0 (the table top)
  std::array<double, 4> size{};                      // half-extent x, half-extent y, max elevation, base thickness (m)
  int nrow = 0;                                      // nodes along y
  int ncol = 0;                                      // nodes along x
  double cell_size = 0.0;                            // m, node spacing in x and y
  std::vector<float> data;                           // nrow·ncol elevations / size[2], in [0, 1]
};

// Writes `grid` as a MuJoCo custom binary hfield file (int32 nrow, int32 ncol, float32 data). MuJoCo
// 2.2.2 reads such a file in memory order (no row flip) and rescales it to [0, 1], which leaves our
// data unchanged; `<hfield file=... size=grid.size>` therefore reproduces the layout above (tested).
// Throws std::runtime_error when the file cannot be written.
void writeHeightfieldFile(const HeightfieldGrid& grid, const std::string& path);

// Right-handed frame on a vessel centre line: tangent along increasing t, lateral ≈ n, up ≈ z.
struct VesselFrame {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  Eigen::Vector3d tangent = Eigen::Vector3d::UnitX();
  Eigen::Vector3d lateral = Eigen::Vector3d::UnitY();
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  double radius = 0.0;  // m
};

struct PhantomBump {
  Eigen::Vector2d center;  // m, B-frame x, y
  double amplitude;        // m
  double sigma;            // m, standard deviation
};

class Phantom {
 public:
  static constexpr double kFilletRatio = 0.25;          // fillet radius / (flatten·r)
  static constexpr double kCapRatio = 0.5;              // cap length / end radius
  static constexpr double kStickerRadius = 0.006;       // m
  static constexpr double kHeightfieldMargin = 0.05;    // m of table around the arm's footprint
  static constexpr double kHeightfieldBaseThickness = 0.01;  // m, MuJoCo hfield size[3]
  static constexpr std::uint64_t kBumpSeedSalt = 0x62756d7073ULL;  // "bumps"
  static constexpr std::uint64_t kStiffnessSeedSalt = 0x7374696666ULL;  // "stiff"

  // Validates the spec (throws PhantomSpecError) and derives the geometry.
  explicit Phantom(PhantomSpec spec);
  static Phantom fromFile(const std::string& path);
  static Phantom fromYaml(const std::string& yaml_text, const std::string& source_name);

  const PhantomSpec& spec() const { return spec_; }

  // ---- frame of the arm (real-time safe)
  double tableHeight() const { return origin_.z(); }
  const Eigen::Vector3d& axisDirection() const { return axis_; }     // a
  const Eigen::Vector3d& lateralDirection() const { return lateral_; }  // n = z × a
  double tOfPoint(const Eigen::Vector3d& p_B) const;       // fraction along a of p's projection
  double lateralOfPoint(const Eigen::Vector3d& p_B) const;  // m, signed offset along n from the ridge
  double armRadius(double t) const;  // m, horizontal semi-axis r(t), linear taper (extrapolated outside [0, 1])
  double filletStart(double t) const;    // m, |u| beyond which the fillet replaces the ellipse, 0 ≤ t ≤ 1
  double footprintHalfWidth(double t) const;  // m, |u| where the skin meets the table, 0 ≤ t ≤ 1

  // ---- skin surface (real-time safe); x, y in B, m
  double surfaceHeight(double x, double y) const;            // B-frame z of the top surface
  Eigen::Vector2d surfaceGradient(double x, double y) const;  // (∂z/∂x, ∂z/∂y), analytic
  Eigen::Vector3d surfaceNormal(double x, double y) const;    // unit, upward (z > 0)
  bool onArm(double x, double y) const;                       // surface there is the arm, not the table
  Eigen::Vector3d armAxisPoint(double t) const;               // ridge point at fraction t, on the skin

  // ---- anatomy, ground truth (real-time safe); t is clamped to [0, 1], k is a vein index
  static constexpr double kVesselClearance = 0.0005;  // m between vessel walls
  static constexpr std::uint64_t kPulseSeedSalt = 0x70756c7365ULL;  // "pulse"
  int veinCount() const { return static_cast<int>(veins_.size()); }
  const PhantomVeinSpec& veinSpec(int k) const { return k == 0 ? spec_.vein : spec_.other_veins[k - 1]; }
  int veinIndex(const std::string& id) const;   // −1 when no vein has that id (allocates: not for a tick)
  bool veinExists(int k, double t) const;       // t within the vein's [from, to]
  double veinDepth(int k, double t) const;      // m below the skin
  double veinLateral(int k, double t) const;    // m from the ridge along n
  double veinRadius(int k, double t) const;     // m, at rest
  Eigen::Vector3d veinCenter(int k, double t) const;
  Eigen::Vector3d veinTangent(int k, double t) const;  // unit dC/dt
  VesselFrame veinFrame(int k, double t) const;
  double collapseForce(int k) const { return veinSpec(k).collapse_force; }
  // The thrombus of vein k at t (the one keeping the largest section open where several overlap).
  struct Thrombus {
    bool present = false;
    double residual_open = 1.0;  // PhantomThrombusSpec; 1 and compliance 1 when there is none
    double compliance = 1.0;
    // Section fraction it keeps under full compression: (1 − compliance)·residual_open, 0 if none.
    double leastOpen() const { return present ? (1.0 - compliance) * residual_open : 0.0; }
  };
  Thrombus thrombusAt(int k, double t) const;
  // The target vein (k = 0):
  double veinDepth(double t) const { return veinDepth(0, t); }
  double veinLateral(double t) const { return veinLateral(0, t); }
  Eigen::Vector3d veinCenter(double t) const { return veinCenter(0, t); }
  Eigen::Vector3d veinTangent(double t) const { return veinTangent(0, t); }
  VesselFrame veinFrame(double t) const { return veinFrame(0, t); }
  double veinRadius(double t) const { return veinRadius(0, t); }
  double veinArcLength(double t) const;          // m along the target vein's centre line from t = 0
  double veinLength() const { return vein_arc_table_.back(); }
  double veinTAtArcLength(double arc) const;     // inverse of veinArcLength, arc clamped to [0, veinLength()]
  // The target vein's thrombus: 1 outside every thrombus, else its residual_open.
  double thrombusResidualOpen(double t) const;
  double collapseForce() const { return collapseForce(0); }
  Eigen::Vector3d arteryCenter(double t) const;
  VesselFrame arteryFrame(double t) const;                // radius: the mean radius
  double arteryRadius() const { return spec_.artery.radius; }
  double arteryRadiusAt(double time) const;               // m at time (s): the pulse
  // Air gap (m) a probe face point over plan point (x, y) must press out to couple there: the
  // largest gap of the coupling_loss patches under it, negative where the skin has gel.
  double couplingGap(double x, double y) const;
  double stiffness() const { return spec_.arm.stiffness; }
  double damping() const { return spec_.arm.damping; }
  // Local tissue stiffness scale s under the plan point (x, y) in B, in [0.2, 1.8] (see above).
  double stiffnessScale(double x, double y) const;

  // Stickers sit on the ridge line (u = 0) at stickers.start / stickers.end, on the skin.
  double stickerT(bool start) const { return start ? spec_.stickers.start : spec_.stickers.end; }
  Eigen::Vector3d stickerCenter(bool start) const { return armAxisPoint(stickerT(start)); }
  double stickerRadius() const { return kStickerRadius; }

  const std::vector<PhantomBump>& bumps() const { return bumps_; }

  // ---- not real-time safe
  // n ≥ 2 points above vein centres evenly spaced in t from stickers.start to stickers.end. Each
  // point S solves S − V = d·N(S) (the skin normal through S passes through the vein centre V) by
  // the fixed-point iteration x ← V.xy + ((h(x) − V.z)/N_z(x))·N.xy(x) from the vertical projection,
  // until the step is below 1e-12 m. Throws std::invalid_argument for n < 2.
  OraclePath oraclePath(int n) const;

  // Grid covering the arm's footprint plus kHeightfieldMargin of table, node spacing cell_size (m).
  // Throws std::invalid_argument unless 0 < cell_size and the grid has at most 2^26 nodes.
  HeightfieldGrid heightfield(double cell_size) const;

 private:
  struct CubicSpline {
    std::vector<double> values;  // at knots k/(N−1)
    std::vector<double> second;  // second derivatives (natural: zero at both ends)
    double value(double t) const;
    double derivative(double t) const;
  };
  struct ArmSample {
    double height;    // m above the table, bumps excluded
    double d_s, d_u;  // ∂height/∂s, ∂height/∂u
    double mask;      // normalised profile height in [0, 1]
    double mask_s, mask_u;
  };

  // A vein's own course and, when it merges, the vein it blends from.
  struct VeinCourse {
    CubicSpline depth;
    CubicSpline lateral;
    double radius = 0.0;
    double from = 0.0, to = 1.0;
    int parent = -1;             // vein index it parts from at `from`, −1 none
    double merge_length = 0.0;
  };
  // depth, lateral (m) and radius of vein k at t, and their derivatives per unit t.
  struct CourseSample {
    double depth, lateral, radius;
    double depth_rate, lateral_rate;
  };

  static CubicSpline makeSpline(const std::vector<double>& values);
  void sampleArm(double s, double u, ArmSample* out) const;
  double bumpSum(double x, double y, Eigen::Vector2d* gradient) const;
  CourseSample course(int k, double t) const;
  Eigen::Vector2d veinPlanPoint(int k, double t) const;
  Eigen::Vector3d veinVelocity(int k, double t) const;  // dC/dt, m per unit t
  void checkClearances() const;  // throws PhantomSpecError (see the class comment)

  PhantomSpec spec_;
  Eigen::Vector3d origin_;
  Eigen::Vector3d axis_;
  Eigen::Vector3d lateral_;
  double length_;
  double radius0_;
  double taper_;        // dr/ds (dimensionless)
  double cap0_, cap1_;  // m, cap lengths at the proximal and distal ends
  double flatten_;
  // Normalised profile (horizontal semi-axis 1): ellipse for q ≤ q_tangent_, fillet arc of radius
  // fillet_ centred at (q_center_, fillet_) for q_tangent_ < q < q_center_, table beyond.
  double fillet_;
  double q_tangent_;
  double q_center_;
  std::vector<PhantomBump> bumps_;
  double along_amplitude_ = 0.0;    // tissue.variation.along (0 when plant.ideal)
  double around_amplitude_ = 0.0;   // tissue.variation.around (0 when plant.ideal)
  std::array<double, 3> along_weight_{};   // a_k / Σ a
  std::array<double, 3> along_phase_{};    // φ_k, rad
  std::array<double, 2> around_weight_{};  // b_k / Σ b
  std::array<double, 2> around_phase_{};   // ψ_k, rad
  std::vector<VeinCourse> veins_;      // index k, the target vein first
  double pulse_phase_ = 0.0;           // rad, φ of the artery's pulse
  std::vector<double> vein_arc_table_;  // target vein's arc length at t = k / (size − 1)
};

}  // namespace robdvt
