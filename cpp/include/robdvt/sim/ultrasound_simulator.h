// Simulated ultrasound B-mode: the phantom anatomy sliced in the image plane of the probe, with
// the tissue compressed by the probe's indentation and the vein collapsing under probe force.
//
// Image geometry (paper Sec. III, "US probe calibration"): W columns along the footprint L_p
// (y_P), H rows along the imaging depth D_img (z_P), image plane x_P = 0. Pixel (row, col) is the
// sample at exactly
//   x_P = 0,   y_P = L_p/W · col − L_p/2,   z_P = D_img/H · row        (^P_I T, see imageToProbe)
// so row 0 is the transducer face (the skin when in contact), column 0 the −y_P end of the array.
// Images are row-major, row 0 first, 8-bit.
//
// Physics (all quasi-static, from one contact state):
//  * Indentation: the probe face's per-point penetration from TissueContact (its middle row of
//    face points, x_P = 0, measured along the skin normal, divided by the normal's cosine to the
//    probe axis and interpolated along y_P) gives d(y) along z_P per column. Columns with d < 0 see a
//    gel-filled gap of thickness −d (anechoic) above the skin; beyond kMaxGelGap no coupling (black).
//    "No contact" (TissueContactState::in_contact false) gives an all-black image and empty mask.
//  * Tissue compression: along each column the tissue between the undeformed skin and the table
//    (thickness Z_t along the probe axis) is compressed uniformly, strain d/Z_t. Image depth z maps
//    to depth below the undeformed skin ζ = z·Z_t/(Z_t − d) for d > 0, ζ = z + d for d ≤ 0; the
//    undeformed material point is X = F(y) + (ζ − d)·z_P (F = face point). Layers (skin, fat,
//    fascia, muscle, bone, table), their echo and their speckle are evaluated at X, so speckle comes
//    from scatterers fixed in tissue coordinates and follows the tissue as it moves. The bone is a
//    cylinder along the arm axis under the ridge (UltrasoundParams bone_*), not part of the spec.
//  * Vessels are incompressible inclusions placed at their displaced centres: each vessel is
//    approximated by its tangent line where its centre line crosses the image plane (exact for a
//    straight vessel; error ≈ r²/(2ρ) for curvature radius ρ); its cross-section (perpendicular to
//    the tangent) is cut by the image plane. Every vein of the phantom is imaged, and the artery.
//    A section collapses along the probe axis: semi-axes R(1 + kVeinWidening·c) across and R(1 − c)
//    along the compression. Each vein collapses by its own collapse force F: c = min(1, f·w/F),
//    where f is the contact force and w = σ_z(vessel)/σ_z(centre) the Boussinesq point-load pressure
//    of the face points (weighted by their indentation) at the vessel relative to the point
//    straight under the probe centre at the same depth (w = 1 directly under the probe, less
//    off-centre). Inside a thrombus the section keeps at least the clot's share of its rest area,
//    residual_open·(1 − compliance·y), y = min(1, f·w/(kClotYieldRatio·F)): a rigid clot
//    (compliance 0) stops the walls at residual_open, a compliant one yields as the force grows;
//    the echogenic clot of that area lies against the deep wall. The artery's radius pulses with
//    the frame's time (Phantom::arteryRadiusAt) and it flattens by at most kArteryMaxFlattening
//    (c = f·w/artery.collapse_force); its wall is thicker and brighter than a vein's.
//  * Coupling: a column couples where its indentation d exceeds −kMaxGelGap (gel fills a smaller
//    gap), or exceeds the patch's air gap over a skin patch without gel (coupling_loss); an
//    uncoupled column is an acoustic shadow showing only the face's reverberations (bright lines
//    every kReverbSpacing, fading with depth), so pressing harder shrinks a patch's shadow.
//  * Echo: per-tissue backscatter amplitude × complex speckle (hashed scatterers on a lattice in
//    tissue coordinates — arm axis, lateral, vertical; coarser along the arm axis, the elevation
//    direction of a transverse scan — trilinearly interpolated) + specular interfaces (skin line,
//    fat septa, fascia, vessel walls and bone surface brightest where they face the beam, table);
//    two-way attenuation accumulated down each column (blood attenuates little → posterior
//    enhancement; bone transmits ~1 % → acoustic shadow) with time-gain compensation; baseband
//    PSF (Gaussian, axial and depth-dependent lateral width); envelope; log compression.
//
// Ground truth (training and evaluation only, never published to the pipeline): a label image
// (per pixel the vessel whose lumen it lies in: vein k → k + 1, the artery → kArteryLabel, clot
// included), the walls of veins collapsed beyond kCollapsedWallCollapse (a closed vein's coapted
// walls), the vein mask (any vein) with its centroid in pixels and in B, per column whether it is
// coupled, and per vessel its analytic section, centre and state.
//
// Frames: the phantom's anatomy is queried in the phantom's frame A (phantom.h); simulate()
// converts the probe pose T_B_P into that frame in one place, with the patient's pose T_B_A
// (patient_motion.h; identity: the still patient), and returns every position of the frame's truth
// (VesselTruth centres, mask_centroid_B) in B.
//
// Units: SI (m, N, m²); `_db` in dB, `_db_per_m` in dB per metre of depth (two-way).
// Threads and real time: an UltrasoundSimulator owns preallocated buffers; simulate() does not
// allocate once its frame has the simulator's size (and vein count), takes ~3 ms for 256×256 at -O2 on one core,
// and is not for the control tick (run it on a sensor thread). One simulate() at a time per
// instance; instances are independent. The Phantom must outlive the simulator.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "robdvt/core/pose_math.h"
#include "robdvt/robot/ultrasound_geometry.h"
#include "robdvt/sim/phantom.h"
#include "robdvt/sim/tissue_contact.h"

namespace robdvt {

// Appearance and tissue model. Defaults give a forearm-like image on the default phantom; the
// ranges in brackets are what `robdvt sim us-dataset --randomize` draws from
// (python/robdvt/sim/randomize.py ULTRASOUND_RANGES; tests/python/test_sim_dataset.py keeps the two
// in step).
struct UltrasoundParams {
  // Layers (depths below the undeformed skin along the probe axis, m)
  double skin_thickness = 0.0012;        // [0.0008, 0.0018]
  double fat_thickness = 0.0045;         // mean subcutaneous fat, [0.003, 0.007]
  double fat_variation = 0.3;            // relative smooth variation over the arm, [0.1, 0.4]
  double fascia_thickness = 0.0006;      // bright line at the fat–muscle boundary
  // Bone: a cylinder along the arm axis under the ridge, centre bone_height_ratio·(arm height)
  // above the table, radius bone_radius_ratio·r(t)
  double bone_height_ratio = 0.25;       // [0.2, 0.3]
  double bone_radius_ratio = 0.15;       // [0.12, 0.18]
  // Backscatter amplitudes (linear, muscle = 1)
  double echo_skin = 4.0;
  double echo_fat = 0.3;                 // [0.2, 0.45]
  double echo_septa = 2.0;
  double echo_muscle = 1.0;              // [0.8, 1.2]
  double echo_muscle_fibres = 1.8;       // extra brightness of perimysium spots
  double echo_fascia = 3.5;
  double echo_blood = 0.03;
  double echo_clot = 0.4;                // [0.25, 0.6]
  double echo_wall = 3.0;
  double echo_bone = 20.0;
  double echo_table = 5.0;
  // Two-way attenuation, dB/m
  double attenuation_gel = 20.0;
  double attenuation_skin = 900.0;
  double attenuation_fat = 550.0;
  double attenuation_muscle = 1000.0;    // [800, 1200]
  double attenuation_blood = 40.0;
  double attenuation_clot = 600.0;
  double attenuation_bone = 40000.0;     // → ~1 % amplitude through the bone surface band
  double tgc_db_per_m = 850.0;           // time-gain compensation (two-way), [700, 950]
  // Display
  double gain_db = 0.0;                  // overall brightness, [-6, 6]
  double dynamic_range_db = 60.0;        // [50, 70]
  // Speckle and PSF
  double speckle = 1.0;                  // fully developed speckle = 1; 0 = smooth, [0.7, 1.0]
  double psf_axial_sigma = 0.00018;      // m, [0.00015, 0.00025]
  double psf_lateral_sigma = 0.0002;     // m at the focus, [0.00016, 0.0003]
  double psf_lateral_growth = 0.006;     // m of lateral σ per m of distance from the focus
  double focus_depth = 0.02;             // m
  double scatterer_cell = 0.00018;       // m, scatterer lattice in the image plane
  double scatterer_cell_elevation = 0.0006;  // m, along the arm axis (elevation beam width)
  std::uint64_t seed = 0;                // speckle seed; UltrasoundSimulator mixes in the phantom's
};

// Ground truth of one vessel in one frame.
struct VesselTruth {
  bool present = false;          // centre line crosses the image plane where the vessel exists
  bool visible = false;          // present, and its centre inside the image and coupled
  double t = 0.0;                // fraction along the arm where it crosses the plane
  Eigen::Vector3d center_B = Eigen::Vector3d::Zero();       // displaced centre, in B
  Eigen::Vector2d center_px = Eigen::Vector2d::Zero();      // (row, col) of center_B
  Eigen::Vector3d rest_center_B = Eigen::Vector3d::Zero();  // undeformed centre line point, B
  double rest_radius = 0.0;      // m (the artery: its radius at this frame's time)
  double collapse = 0.0;         // c in [0, 1]
  double pressure_ratio = 0.0;   // w, see above
  bool thrombosed = false;       // crossing inside a thrombus of this vein
  double residual_open = 1.0;    // the thrombus' residual_open (1 when healthy)
  double compliance = 1.0;       // the thrombus' compliance (1 when healthy)
  double least_open = 0.0;       // section fraction the thrombus keeps under full compression
  double coupled = 0.0;          // fraction of the columns its section spans that are coupled
  double area = 0.0;             // m², analytic section area in the image plane
  double rest_area = 0.0;        // m², same at zero force
};

inline constexpr std::uint8_t kArteryLabel = 255;  // UltrasoundFrame::labels of the artery's lumen

// One simulated frame. Sizes follow the simulator's geometry.
struct UltrasoundFrame {
  int width = 0;
  int height = 0;
  double time = 0.0;                // s, acquisition time (the artery's pulse)
  std::vector<std::uint8_t> image;  // B-mode, row-major, row 0 = face
  std::vector<std::uint8_t> mask;   // ground truth: 1 inside any vein's section, 0 outside
  std::vector<std::uint8_t> labels; // ground truth lumen per pixel: 0 none, k + 1 vein k, kArteryLabel
  std::vector<std::uint8_t> collapsed_walls;  // 1 on the walls of a vein collapsed ≥ kCollapsedWallCollapse
  std::vector<std::uint8_t> column_coupled;   // per column: 1 coupled, 0 shadow (or no contact)
  double coupled_fraction = 0.0;    // share of the columns that are coupled
  bool in_contact = false;
  double contact_force = 0.0;       // N, probe on tissue along +z_P (spring + damping model)
  Pose T_B_P;                       // probe pose at acquisition
  std::vector<VesselTruth> veins;   // per phantom vein k (Phantom::veinCount())
  VesselTruth vein;                 // veins[0], the target vein
  VesselTruth artery;
  std::vector<int> vein_pixels;     // per vein k, pixels labelled k + 1
  int mask_pixels = 0;              // pixels inside any vein
  Eigen::Vector2d mask_centroid_px = Eigen::Vector2d::Zero();  // (row, col) of mask, NaN-free: 0 if empty
  Eigen::Vector3d mask_centroid_B = Eigen::Vector3d::Zero();   // ^B_I T of the centroid

  void resize(int new_width, int new_height, int vein_count);
  double maskArea(const UltrasoundGeometry& geometry) const {  // m²
    return mask_pixels * geometry.colSpacing() * geometry.rowSpacing();
  }
};

class UltrasoundSimulator {
 public:
  static constexpr double kMaxGelGap = 0.0015;     // m of face–skin gap the gel still couples
  static constexpr double kClotYieldRatio = 2.0;   // a compliant clot yields fully at this × the vein's collapse force
  static constexpr double kCollapsedWallCollapse = 0.85;  // c from which a vein's walls count as coapted
  static constexpr double kArteryWallGain = 1.5;   // artery wall echo / vein wall echo
  static constexpr double kReverbSpacing = 0.0011; // m between a shadowed column's reverberation lines
  static constexpr double kReverbDecay = 0.006;    // m of depth over which they fade by e
  static constexpr double kReverbEcho = 3.0;       // amplitude of the first line (muscle = 1)
  static constexpr double kVeinWidening = 0.57;    // ≈ perimeter-preserving flattening
  static constexpr double kClotWallOffset = 0.8;   // clot shift towards the deep wall, 0..1
  static constexpr double kWallThickness = 0.0005; // m, vessel wall echo
  static constexpr double kBoneSurface = 0.001;    // m, bright band at the bone's surface
  static constexpr double kTableLine = 0.0008;     // m, bright band at the phantom's base
  static constexpr std::uint64_t kSpeckleSeedSalt = 0x7370656b6c65ULL;  // "speckle"

  // `tissue` is the contact model whose states simulate() will be given (its face points are
  // copied; the middle row, x_P = 0, is the imaging plane). Throws std::invalid_argument naming
  // the field for a non-positive size or extent, a parameter out of its physical range, or a
  // face without points at x_P = 0.
  UltrasoundSimulator(const Phantom& phantom, const TissueContact& tissue,
                      const UltrasoundGeometry& geometry = {}, const UltrasoundParams& params = {});

  const UltrasoundGeometry& geometry() const { return geometry_; }
  const UltrasoundParams& params() const { return params_; }
  const Phantom& phantom() const { return phantom_; }

  // The frame for probe pose T_B_P and the contact state TissueContact computed for that pose, at
  // time `time` (s: robot time of acquisition, which the artery's pulse follows).
  void simulate(const Pose& T_B_P, const TissueContactState& contact, UltrasoundFrame& frame,
                double time = 0.0);
  // The same with the phantom at pose T_B_A (`contact` computed with that pose).
  void simulate(const Pose& T_B_P, const Pose& T_B_A, const TissueContactState& contact,
                UltrasoundFrame& frame, double time);


  // Tissue classes of a pixel (index into the per-class echo and attenuation tables).
  enum Tissue : int {
    kUncoupled, kGel, kSkin, kFat, kSepta, kFascia, kMuscle, kFibre, kBone, kBoneInterior, kTable,
    kBelowTable, kBlood, kClot, kWall, kArteryWall, kTissueCount
  };

 private:
  // Per image column: the compression mapping and the layer depths ζ (m below the undeformed skin).
  struct Column {
    bool coupled = false;
    float fade = 0.0f;                  // coupling ramp at the edge of the gel gap
    double indentation = 0.0;           // d along the probe axis, m
    double scale = 1.0;                 // ζ = z·scale + offset
    double offset = 0.0;
    double fat_end = 0.0, fascia_end = 0.0;
    double septa[2] = {0.0, 0.0};
    double muscle_line = 0.0;
    double bone_entry = 1e9, bone_exit = 1e9;
    float bone_gain = 1.0f;             // specular factor of the bone surface on this column
    double table = 1e9;
    Eigen::Vector3d lattice0 = Eigen::Vector3d::Zero();  // scatterer lattice coordinates at ζ = 0
    Eigen::Vector3d lattice_step = Eigen::Vector3d::Zero();  // per m of ζ
  };
  // A vessel's section in image coordinates: a_w = w·(Δy, Δz), a_c = c·(Δy, Δz) relative to the
  // displaced centre (y0, z0), inside the lumen when (a_w/A)² + (a_c/B)² < 1.
  struct Vessel {
    bool active = false;
    bool vein = false;
    std::uint8_t label = 0;   // UltrasoundFrame::labels value of its lumen
    bool collapsed = false;   // vein collapsed ≥ kCollapsedWallCollapse: walls marked in collapsed_walls
    double y0 = 0.0, z0 = 0.0;
    Eigen::Vector2d w = Eigen::Vector2d::Zero(), c = Eigen::Vector2d::Zero();
    double A = 0.0, B = 0.0, wall = 0.0;
    bool clot = false;
    double clot_scale = 0.0, clot_offset = 0.0;
    int row0 = 0, row1 = -1, col0 = 0, col1 = -1;  // bounding box, inclusive
  };

  // The 8 lattice-corner scatterers of one column's last pixel.
  struct CornerCache {
    bool valid = false;
    std::int64_t i0 = 0, i1 = 0, i2 = 0;
    float re[8] = {}, im[8] = {};
  };

  void scattererAt(const Eigen::Vector3d& xi, CornerCache& cache, float* re, float* im) const;
  void prepareColumns(const Pose& T_B_P, const Eigen::Matrix3d& R, const TissueContactState& contact);
  double axialIndentation(double y) const;  // d(y), m, interpolated over the middle face row
  void columnMapping(const Eigen::Vector3d& face_point, const Eigen::Vector3d& z_axis, double d,
                     double* scale, double* offset) const;
  // Vessel index: 0 … veinCount − 1 the veins, veinCount the artery.
  bool isArtery(int vessel) const { return vessel == phantom_.veinCount(); }
  Eigen::Vector3d vesselCenter(int vessel, double t) const;
  bool solveCrossing(int vessel, const Eigen::Vector3d& p, const Eigen::Vector3d& x_axis,
                     double* t) const;
  void prepareVessel(int vessel, const Pose& T_B_P, const Eigen::Matrix3d& R,
                     const TissueContactState& contact, double time, Vessel& out,
                     VesselTruth& truth) const;
  double pressureRatio(const TissueContactState& contact, double y, double depth) const;
  void render(UltrasoundFrame& frame);
  void convolve();
  void compress(UltrasoundFrame& frame) const;

  const Phantom& phantom_;
  UltrasoundGeometry geometry_;
  UltrasoundParams params_;
  std::uint64_t seed_;
  double gain_db_ = 0.0;                 // params.gain_db + the phantom's ultrasound.gain_db
  std::array<Eigen::Vector3d, TissueContactState::kPoints> face_points_;
  std::vector<int> middle_row_;          // face point indices with x_P = 0, by increasing y_P
  std::vector<double> middle_indentation_;  // per middle-row point, along the probe axis, m
  std::vector<Column> columns_;
  std::vector<float> field_re_, field_im_, scratch_re_, scratch_im_;
  std::vector<float> column_transmission_;
  std::vector<CornerCache> corner_cache_;
  std::vector<float> row_tgc_;
  std::vector<float> row_reverb_;        // per row, a shadowed column's reverberation amplitude
  std::vector<float> axial_kernel_;
  std::vector<float> lateral_kernels_;  // per row, lateral_stride_ taps (centred, zero padded)
  std::vector<int> lateral_half_;        // per row, taps used on each side
  int lateral_stride_ = 0;
  int axial_half_ = 0;
  int last_echo_row_ = -1;  // deepest row render() gave an echo, this frame
  std::array<float, kTissueCount> echo_{};               // backscatter amplitude per class
  std::array<float, kTissueCount> step_transmission_{};  // two-way amplitude factor per row
  std::vector<Vessel> vessels_;                          // the veins, then the artery
};

// The image geometry of the phantom's scanner presets (ultrasound.depth; 256 × 256 over L_p).
UltrasoundGeometry ultrasoundGeometry(const PhantomSpec& spec);

// Contact model parameters of the simulated probe face on `phantom`: the same spring model and
// face (10 mm × L_p) as MujocoWorld's (tests/cpp/test_ultrasound_simulator.cpp checks they agree).
TissueContactParams probeContactParams(const Phantom& phantom);

// Quasi-static probe placement on the oracle path (benchmarks, tests, datasets): the pose at
// normalised arc length s ∈ [0, 1] (z_P along the oracle axis into the skin, x_P along increasing
// s, y_P = z_P × x_P), pushed along z_P until TissueContact's normal force (at rest) equals
// `force` (N, ≥ 0; 0 = face just touching). `lateral` ≠ 0 moves the probe that far (m) along
// y_P over the skin and aligns z_P with the skin normal there (the vein is then off-centre).
// Returns the pose and fills `contact`.
// Throws std::invalid_argument for s outside [0, 1] or a negative force. Allocates (oracle path).
Pose placeProbeOnOraclePath(const Phantom& phantom, const TissueContact& tissue, double s,
                            double force, double lateral, TissueContactState& contact);

// Same for an explicit skin point, probe axis (into the skin) and scan direction (any vector
// not parallel to the axis; its component ⟂ axis becomes x_P).
Pose placeProbe(const TissueContact& tissue, const Eigen::Vector3d& skin_point,
                const Eigen::Vector3d& axis, const Eigen::Vector3d& scan_direction, double force,
                TissueContactState& contact);

}  // namespace robdvt
