#include "robdvt/sim/ultrasound_simulator.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>

#include "robdvt/sim/mujoco_world.h"

namespace robdvt {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kProbeFaceElevation = 0.010;  // m along x_P, as MujocoWorld's probe face
constexpr double kFar = 1e9;                   // m, "no such boundary on this column"
constexpr double kMinObliquity = 0.2;          // cos of the steepest skin the face row is read at
constexpr double kGelFade = 0.0003;            // m, coupling ramp at the gel gap's edge
constexpr double kSeptumHalf = 0.00015;        // m, half thickness of a fat septum
constexpr double kMuscleLineHalf = 0.00025;    // m, half thickness of the intramuscular fascia
constexpr double kFibreCells = 3.0;            // perimysium lattice / scatterer lattice
constexpr double kFibreThreshold = 0.8;        // fraction of fibre cells that are dark
constexpr double kArteryWall = 0.0008;         // m
constexpr int kMaxCrossingIterations = 80;
constexpr double kCrossingTolerance = 1e-10;   // m

std::uint64_t splitmix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

std::uint64_t latticeHash(std::int64_t a, std::int64_t n, std::int64_t z, std::uint64_t seed) {
  return splitmix(seed ^ (static_cast<std::uint64_t>(a) * 0x9e3779b185ebca87ULL) ^
                  (static_cast<std::uint64_t>(n) * 0xc2b2ae3d27d4eb4fULL) ^
                  (static_cast<std::uint64_t>(z) * 0x165667b19e3779f9ULL));
}

// Complex scatterer of unit mean power from 32 bits of a hash.
inline void scatterer(std::uint64_t h, float* re, float* im) {
  constexpr float kScale = 1.2247449f / 32768.0f;  // uniform in [−√1.5, √1.5): variance ½ each
  *re = (static_cast<float>(h & 0xffff) - 32768.0f) * kScale;
  *im = (static_cast<float>((h >> 16) & 0xffff) - 32768.0f) * kScale;
}

// floor(x) for |x| < 2^62 without a libm call (x86-64 without SSE4.1 has no floor instruction).
inline std::int64_t floorInt(double x) {
  const auto i = static_cast<std::int64_t>(x);
  return i - (x < static_cast<double>(i));
}

}  // namespace

// Scatterer field at lattice coordinates xi: trilinear interpolation of unit-power complex
// scatterers on the integer lattice, renormalised to unit power (interpolating independent values
// with weights w_k lowers the power by Σ w_k²), so the field moves smoothly with the tissue.
// Down a column xi.z grows by about one cell per row while the other cell indices rarely change,
// so the column's cache keeps the 8 corner scatterers and recomputes only the new ones.
void UltrasoundSimulator::scattererAt(const Eigen::Vector3d& xi, CornerCache& cache, float* re,
                                      float* im) const {
  const std::int64_t i0 = floorInt(xi.x()), i1 = floorInt(xi.y()), i2 = floorInt(xi.z());
  const bool same_column_cell = cache.valid && cache.i0 == i0 && cache.i1 == i1;
  if (!(same_column_cell && cache.i2 == i2)) {
    int first = 0;
    if (same_column_cell && cache.i2 + 1 == i2) {
      for (int k = 0; k < 4; ++k) {
        cache.re[k] = cache.re[k + 4];
        cache.im[k] = cache.im[k + 4];
      }
      first = 4;
    }
    for (int corner = first; corner < 8; ++corner) {
      scatterer(latticeHash(i0 + (corner & 1), i1 + ((corner >> 1) & 1), i2 + (corner >> 2), seed_),
                &cache.re[corner], &cache.im[corner]);
    }
    cache.valid = true;
    cache.i0 = i0;
    cache.i1 = i1;
    cache.i2 = i2;
  }
  const float b[3] = {static_cast<float>(xi.x() - i0), static_cast<float>(xi.y() - i1),
                      static_cast<float>(xi.z() - i2)};
  float sum_re = 0.0f, sum_im = 0.0f, power = 0.0f;
  for (int corner = 0; corner < 8; ++corner) {
    const float w = ((corner & 1) ? b[0] : 1.0f - b[0]) * ((corner & 2) ? b[1] : 1.0f - b[1]) *
                    ((corner & 4) ? b[2] : 1.0f - b[2]);
    sum_re += w * cache.re[corner];
    sum_im += w * cache.im[corner];
    power += w * w;
  }
  const float norm = 1.0f / std::sqrt(power);
  *re = sum_re * norm;
  *im = sum_im * norm;
}

namespace {

// 10·log10(x) for x > 0, within 0.01 dB (exponent + cubic on the mantissa).
inline float fastDb(float x) {
  std::uint32_t bits;
  std::memcpy(&bits, &x, sizeof(bits));
  const float exponent = static_cast<float>(static_cast<int>((bits >> 23) & 0xff) - 127);
  bits = (bits & 0x007fffff) | 0x3f800000;
  float m;
  std::memcpy(&m, &bits, sizeof(m));
  // log2(m) on [1, 2): minimax-like cubic
  const float log2m = ((0.15824871f * m - 1.05187502f) * m + 3.04788415f) * m - 2.15428564f;
  return 3.01029996f * (exponent + log2m);
}

double smoothstep(double x) {
  x = std::min(1.0, std::max(0.0, x));
  return x * x * (3.0 - 2.0 * x);
}

void requirePositive(double value, const char* field) {
  if (!(value > 0.0) || !std::isfinite(value)) {
    throw std::invalid_argument(std::string("UltrasoundSimulator: ") + field +
                                " must be a positive number, got " + std::to_string(value));
  }
}

void requireNonNegative(double value, const char* field) {
  if (!(value >= 0.0) || !std::isfinite(value)) {
    throw std::invalid_argument(std::string("UltrasoundSimulator: ") + field +
                                " must be a non-negative number, got " + std::to_string(value));
  }
}

void validate(const UltrasoundGeometry& g, const UltrasoundParams& p) {
  if (g.width < 8 || g.height < 8 || g.width > 4096 || g.height > 4096) {
    throw std::invalid_argument("UltrasoundSimulator: geometry width/height must be in [8, 4096], got " +
                                std::to_string(g.width) + "x" + std::to_string(g.height));
  }
  requirePositive(g.footprint, "geometry.footprint");
  requirePositive(g.depth, "geometry.depth");
  const std::pair<double, const char*> positive[] = {
      {p.skin_thickness, "skin_thickness"}, {p.fat_thickness, "fat_thickness"},
      {p.fascia_thickness, "fascia_thickness"}, {p.bone_height_ratio, "bone_height_ratio"},
      {p.bone_radius_ratio, "bone_radius_ratio"}, {p.dynamic_range_db, "dynamic_range_db"},
      {p.psf_axial_sigma, "psf_axial_sigma"}, {p.psf_lateral_sigma, "psf_lateral_sigma"},
      {p.scatterer_cell, "scatterer_cell"}, {p.scatterer_cell_elevation, "scatterer_cell_elevation"}};
  for (const auto& [value, name] : positive) requirePositive(value, name);
  const std::pair<double, const char*> non_negative[] = {
      {p.echo_skin, "echo_skin"}, {p.echo_fat, "echo_fat"}, {p.echo_septa, "echo_septa"},
      {p.echo_muscle, "echo_muscle"}, {p.echo_muscle_fibres, "echo_muscle_fibres"},
      {p.echo_fascia, "echo_fascia"}, {p.echo_blood, "echo_blood"}, {p.echo_clot, "echo_clot"},
      {p.echo_wall, "echo_wall"}, {p.echo_bone, "echo_bone"}, {p.echo_table, "echo_table"},
      {p.attenuation_gel, "attenuation_gel"}, {p.attenuation_skin, "attenuation_skin"},
      {p.attenuation_fat, "attenuation_fat"}, {p.attenuation_muscle, "attenuation_muscle"},
      {p.attenuation_blood, "attenuation_blood"}, {p.attenuation_clot, "attenuation_clot"},
      {p.attenuation_bone, "attenuation_bone"}, {p.tgc_db_per_m, "tgc_db_per_m"},
      {p.psf_lateral_growth, "psf_lateral_growth"}, {p.focus_depth, "focus_depth"}};
  for (const auto& [value, name] : non_negative) requireNonNegative(value, name);
  if (!(p.fat_variation >= 0.0 && p.fat_variation < 1.0)) {
    throw std::invalid_argument("UltrasoundSimulator: fat_variation must be in [0, 1), got " +
                                std::to_string(p.fat_variation));
  }
  if (!(p.speckle >= 0.0 && p.speckle <= 1.0)) {
    throw std::invalid_argument("UltrasoundSimulator: speckle must be in [0, 1], got " +
                                std::to_string(p.speckle));
  }
  if (!std::isfinite(p.gain_db)) throw std::invalid_argument("UltrasoundSimulator: gain_db must be finite");
}

// Largest collapse c whose section (1 + k c)(1 − c) keeps `open` of the rest area.
double maxCollapse(double open) {
  const double k = UltrasoundSimulator::kVeinWidening;
  const double closed = 1.0 - std::min(1.0, std::max(0.0, open));
  return ((k - 1.0) + std::sqrt((k - 1.0) * (k - 1.0) + 4.0 * k * closed)) / (2.0 * k);
}

}  // namespace

void UltrasoundFrame::resize(int new_width, int new_height, int vein_count) {
  width = new_width;
  height = new_height;
  const std::size_t pixels = static_cast<std::size_t>(new_width) * new_height;
  image.resize(pixels);
  mask.resize(pixels);
  labels.resize(pixels);
  collapsed_walls.resize(pixels);
  column_coupled.resize(static_cast<std::size_t>(new_width));
  veins.resize(static_cast<std::size_t>(vein_count));
  vein_pixels.resize(static_cast<std::size_t>(vein_count));
}

UltrasoundGeometry ultrasoundGeometry(const PhantomSpec& spec) {
  UltrasoundGeometry geometry;
  geometry.depth = spec.ultrasound.depth;
  return geometry;
}

TissueContactParams probeContactParams(const Phantom& phantom) {
  const WorldOptions defaults;
  TissueContactParams params;
  params.law = tissueLaw(phantom.spec());
  params.friction = defaults.friction;
  params.friction_velocity = defaults.friction_velocity;
  params.face_length_x = kProbeFaceElevation;
  params.face_length_y = UltrasoundGeometry{}.footprint;
  return params;
}

UltrasoundSimulator::UltrasoundSimulator(const Phantom& phantom, const TissueContact& tissue,
                                         const UltrasoundGeometry& geometry,
                                         const UltrasoundParams& params)
    : phantom_(phantom), geometry_(geometry), params_(params) {
  validate(geometry_, params_);
  gain_db_ = params_.gain_db + phantom.spec().ultrasound.gain_db;
  vessels_.resize(static_cast<std::size_t>(phantom.veinCount()) + 1);
  seed_ = splitmix(phantom.spec().seed ^ kSpeckleSeedSalt ^ splitmix(params_.seed));
  for (int i = 0; i < TissueContactState::kPoints; ++i) {
    face_points_[i] = tissue.facePoint(i);
    if (std::abs(face_points_[i].x()) < 1e-9) middle_row_.push_back(i);
  }
  if (middle_row_.size() < 2) {
    throw std::invalid_argument("UltrasoundSimulator: the contact model's face has fewer than 2 "
                                "points on its centre line x_P = 0 (use an odd kPointsX)");
  }
  std::sort(middle_row_.begin(), middle_row_.end(),
            [this](int a, int b) { return face_points_[a].y() < face_points_[b].y(); });
  middle_indentation_.assign(middle_row_.size(), 0.0);

  const int W = geometry_.width;
  const int H = geometry_.height;
  columns_.resize(W);
  const std::size_t n = static_cast<std::size_t>(W) * H;
  field_re_.assign(n, 0.0f);
  field_im_.assign(n, 0.0f);
  scratch_re_.assign(n, 0.0f);
  scratch_im_.assign(n, 0.0f);
  column_transmission_.assign(W, 0.0f);
  corner_cache_.assign(W, CornerCache{});

  const double dz = geometry_.rowSpacing();
  const double dy = geometry_.colSpacing();
  row_tgc_.resize(H);
  row_reverb_.resize(H);
  for (int r = 0; r < H; ++r) {
    row_tgc_[r] = static_cast<float>(std::pow(10.0, params_.tgc_db_per_m * r * dz / 20.0));
    // Lines at multiples of kReverbSpacing (the first at the face), each ~0.2 mm thick.
    const double phase = std::fmod(r * dz, kReverbSpacing) / kReverbSpacing;
    const double line = std::pow(std::cos(kPi * phase), 8);
    row_reverb_[r] = static_cast<float>(kReverbEcho * line * std::exp(-r * dz / kReverbDecay));
  }
  // Baseband PSF, separable, each 1-D kernel of unit energy (unit-power speckle stays unit power).
  const double axial_sigma_px = params_.psf_axial_sigma / dz;
  axial_half_ = std::max(1, static_cast<int>(std::ceil(2.5 * axial_sigma_px)));
  axial_kernel_.resize(2 * axial_half_ + 1);
  double energy = 0.0;
  for (int k = -axial_half_; k <= axial_half_; ++k) {
    const double v = std::exp(-0.5 * k * k / (axial_sigma_px * axial_sigma_px));
    axial_kernel_[k + axial_half_] = static_cast<float>(v);
    energy += v * v;
  }
  for (float& v : axial_kernel_) v = static_cast<float>(v / std::sqrt(energy));

  lateral_half_.resize(H);
  int max_half = 1;
  std::vector<double> sigmas(H);
  for (int r = 0; r < H; ++r) {
    const double z = r * dz;
    sigmas[r] = (params_.psf_lateral_sigma + params_.psf_lateral_growth * std::abs(z - params_.focus_depth)) / dy;
    lateral_half_[r] = std::max(1, static_cast<int>(std::ceil(2.5 * sigmas[r])));
    max_half = std::max(max_half, lateral_half_[r]);
  }
  lateral_stride_ = 2 * max_half + 1;
  lateral_kernels_.assign(static_cast<std::size_t>(H) * lateral_stride_, 0.0f);
  for (int r = 0; r < H; ++r) {
    const int half = lateral_half_[r];
    double e = 0.0;
    for (int k = -half; k <= half; ++k) e += std::exp(-k * k / (sigmas[r] * sigmas[r]));
    for (int k = -half; k <= half; ++k) {
      lateral_kernels_[r * lateral_stride_ + k + half] =
          static_cast<float>(std::exp(-0.5 * k * k / (sigmas[r] * sigmas[r])) / std::sqrt(e));
    }
  }

  echo_[kUncoupled] = 0.0f;
  echo_[kGel] = 0.0f;
  echo_[kSkin] = static_cast<float>(params_.echo_skin);
  echo_[kFat] = static_cast<float>(params_.echo_fat);
  echo_[kSepta] = static_cast<float>(params_.echo_septa);
  echo_[kFascia] = static_cast<float>(params_.echo_fascia);
  echo_[kMuscle] = static_cast<float>(params_.echo_muscle);
  echo_[kFibre] = static_cast<float>(params_.echo_muscle + params_.echo_muscle_fibres);
  echo_[kBone] = static_cast<float>(params_.echo_bone);
  echo_[kBoneInterior] = static_cast<float>(0.3 * params_.echo_muscle);
  echo_[kTable] = static_cast<float>(params_.echo_table);
  echo_[kBelowTable] = 0.0f;
  echo_[kBlood] = static_cast<float>(params_.echo_blood);
  echo_[kClot] = static_cast<float>(params_.echo_clot);
  echo_[kWall] = static_cast<float>(params_.echo_wall);
  echo_[kArteryWall] = static_cast<float>(kArteryWallGain * params_.echo_wall);
  const double attenuation[kTissueCount] = {
      0.0, params_.attenuation_gel, params_.attenuation_skin, params_.attenuation_fat,
      params_.attenuation_fat, params_.attenuation_muscle, params_.attenuation_muscle,
      params_.attenuation_muscle, params_.attenuation_bone, params_.attenuation_bone,
      params_.attenuation_bone, params_.attenuation_bone, params_.attenuation_blood,
      params_.attenuation_clot, params_.attenuation_muscle, params_.attenuation_muscle};
  for (int k = 0; k < kTissueCount; ++k) {
    step_transmission_[k] = static_cast<float>(std::pow(10.0, -attenuation[k] * dz / 20.0));
  }
}

double UltrasoundSimulator::axialIndentation(double y) const {
  const int n = static_cast<int>(middle_row_.size());
  const double y0 = face_points_[middle_row_.front()].y();
  const double y1 = face_points_[middle_row_.back()].y();
  const double x = (std::min(y1, std::max(y0, y)) - y0) / (y1 - y0) * (n - 1);
  const int k = std::min(static_cast<int>(x), n - 2);
  const double b = x - k;
  return (1.0 - b) * middle_indentation_[k] + b * middle_indentation_[k + 1];
}

void UltrasoundSimulator::columnMapping(const Eigen::Vector3d& face_point,
                                        const Eigen::Vector3d& z_axis, double d, double* scale,
                                        double* offset) const {
  const double pressed = std::max(d, 0.0);
  double thickness = kFar;  // undeformed skin → table along the probe axis
  if (z_axis.z() < -1e-6) thickness = (phantom_.tableHeight() - face_point.z()) / z_axis.z() + d;
  thickness = std::max(thickness, pressed + 0.002);
  *scale = thickness / (thickness - pressed);
  *offset = std::min(d, 0.0);
}

void UltrasoundSimulator::prepareColumns(const Pose& T_B_P, const Eigen::Matrix3d& R,
                                         const TissueContactState& contact) {
  const Eigen::Vector3d z_axis = R.col(2);
  for (std::size_t k = 0; k < middle_row_.size(); ++k) {
    const Eigen::Vector3d point = T_B_P.position + R * face_points_[middle_row_[k]];
    const Eigen::Vector3d normal = phantom_.surfaceNormal(point.x(), point.y());
    const double obliquity = std::max(kMinObliquity, -normal.dot(z_axis));
    middle_indentation_[k] = contact.point_indentation[middle_row_[k]] / obliquity;
  }
  const Eigen::Vector3d origin(phantom_.spec().arm.origin[0], phantom_.spec().arm.origin[1],
                               phantom_.spec().arm.origin[2]);
  const Eigen::Vector3d& a = phantom_.axisDirection();
  const Eigen::Vector3d& n = phantom_.lateralDirection();
  const double length = phantom_.spec().arm.length;
  const double flatten = phantom_.spec().arm.flatten;
  const std::uint64_t seed = seed_;
  const double phase1 = (seed & 0xffff) * (2.0 * kPi / 65536.0);
  const double phase2 = ((seed >> 16) & 0xffff) * (2.0 * kPi / 65536.0);
  const double phase3 = ((seed >> 32) & 0xffff) * (2.0 * kPi / 65536.0);
  Eigen::Matrix3d lattice;  // B offsets → scatterer lattice coordinates (along a, along n, along z)
  lattice.row(0) = a.transpose() / params_.scatterer_cell_elevation;
  lattice.row(1) = n.transpose() / params_.scatterer_cell;
  lattice.row(2) = Eigen::Vector3d::UnitZ().transpose() / params_.scatterer_cell;

  for (int c = 0; c < geometry_.width; ++c) {
    Column& col = columns_[c];
    const double y = geometry_.colSpacing() * c - 0.5 * geometry_.footprint;
    const double d = axialIndentation(y);
    const Eigen::Vector3d face = T_B_P.position + R.col(1) * y;
    const Eigen::Vector3d skin = face - d * z_axis;  // undeformed skin on this column
    // Coupled beyond −kMaxGelGap (gel), or beyond the air gap over a patch without gel.
    const double gap = phantom_.couplingGap(skin.x(), skin.y());
    const double threshold = gap >= 0.0 ? gap : -kMaxGelGap;
    col.indentation = d;
    col.coupled = d > threshold;
    col.fade = static_cast<float>(smoothstep((d - threshold) / kGelFade));
    if (!col.coupled) continue;
    columnMapping(face, z_axis, d, &col.scale, &col.offset);
    const double along = (skin - origin).dot(a);
    const double across = (skin - origin).dot(n);
    // Layers follow the skin; their thickness varies smoothly in tissue coordinates.
    const double variation = 0.5 * std::sin(2.0 * kPi * along / 0.11 + phase1) +
                             0.5 * std::sin(2.0 * kPi * across / 0.05 + phase2 +
                                            0.7 * std::sin(2.0 * kPi * along / 0.07));
    col.fat_end = params_.skin_thickness + params_.fat_thickness * (1.0 + params_.fat_variation * variation);
    col.fascia_end = col.fat_end + params_.fascia_thickness;
    const double fat = col.fat_end - params_.skin_thickness;
    col.septa[0] = params_.skin_thickness +
                   fat * (0.38 + 0.12 * std::sin(across / 0.004 + along / 0.01 + phase2));
    col.septa[1] = params_.skin_thickness +
                   fat * (0.72 + 0.08 * std::sin(across / 0.006 - along / 0.013 + phase3));
    // Table (phantom base) and bone along the probe axis.
    col.table = z_axis.z() < -1e-6 ? (phantom_.tableHeight() - face.z()) / z_axis.z() + d : kFar;
    col.bone_entry = col.bone_exit = kFar;
    const double t = along / length;
    if (t >= 0.0 && t <= 1.0) {
      const double radius = phantom_.armRadius(t);
      const Eigen::Vector3d centre = origin + a * along +
                                     Eigen::Vector3d::UnitZ() * (params_.bone_height_ratio * flatten * radius);
      const double bone_radius = params_.bone_radius_ratio * radius;
      Eigen::Vector3d q = face - centre;
      q -= q.dot(a) * a;
      const Eigen::Vector3d v = z_axis - z_axis.dot(a) * a;
      const double vv = v.squaredNorm();
      const double qv = q.dot(v);
      const double disc = qv * qv - vv * (q.squaredNorm() - bone_radius * bone_radius);
      if (vv > 1e-12 && disc > 0.0) {
        const double entry = (-qv - std::sqrt(disc)) / vv;
        col.bone_entry = entry + d;
        col.bone_exit = (-qv + std::sqrt(disc)) / vv + d;
        // Specular bone surface: bright where its normal faces the probe.
        const double facing = -(q + entry * v).normalized().dot(z_axis);
        col.bone_gain = static_cast<float>(0.1 + 0.9 * facing * facing);
      }
    }
    const double deep = std::min(std::min(col.bone_entry, col.table), col.fascia_end + 0.03);
    col.muscle_line = col.fascia_end + 0.45 * std::max(0.0, deep - col.fascia_end) +
                      0.002 * std::sin(across / 0.007 + along / 0.02 + phase1);
    col.lattice0 = lattice * (skin - origin);
    col.lattice_step = lattice * z_axis;
  }
}

Eigen::Vector3d UltrasoundSimulator::vesselCenter(int vessel, double t) const {
  return isArtery(vessel) ? phantom_.arteryCenter(t) : phantom_.veinCenter(vessel, t);
}

bool UltrasoundSimulator::solveCrossing(int vessel, const Eigen::Vector3d& p,
                                        const Eigen::Vector3d& x_axis, double* t) const {
  const auto f = [&](double s) { return (vesselCenter(vessel, s) - p).dot(x_axis); };
  double lo = 0.0, hi = 1.0;
  double f_lo = f(lo), f_hi = f(hi);
  if (f_lo * f_hi > 0.0) return false;
  // Illinois regula falsi: bracketed, superlinear.
  int side = 0;
  double s = lo;
  for (int i = 0; i < kMaxCrossingIterations; ++i) {
    s = (lo * f_hi - hi * f_lo) / (f_hi - f_lo);
    const double fs = f(s);
    if (std::abs(fs) < kCrossingTolerance) break;
    if (fs * f_hi > 0.0) {
      hi = s;
      f_hi = fs;
      if (side == -1) f_lo *= 0.5;
      side = -1;
    } else {
      lo = s;
      f_lo = fs;
      if (side == 1) f_hi *= 0.5;
      side = 1;
    }
  }
  *t = s;
  return true;
}

double UltrasoundSimulator::pressureRatio(const TissueContactState& contact, double y,
                                          double depth) const {
  // Boussinesq: vertical stress of point load P at depth h and horizontal distance ρ is
  // 3P h³ / (2π (ρ² + h²)^{5/2}); the face points carry loads ∝ their indentation.
  const double h = std::max(depth, 0.001);
  const double h2 = h * h;
  double at_vessel = 0.0, at_centre = 0.0;
  for (int i = 0; i < TissueContactState::kPoints; ++i) {
    const double load = std::max(contact.point_indentation[i], 0.0);
    if (load <= 0.0) continue;
    const Eigen::Vector3d& q = face_points_[i];
    const double rv = q.x() * q.x() + (q.y() - y) * (q.y() - y) + h2;
    const double rc = q.x() * q.x() + q.y() * q.y() + h2;
    at_vessel += load / (rv * rv * std::sqrt(rv));
    at_centre += load / (rc * rc * std::sqrt(rc));
  }
  return at_centre > 0.0 ? at_vessel / at_centre : 0.0;
}

void UltrasoundSimulator::prepareVessel(int vessel, const Pose& T_B_P, const Eigen::Matrix3d& R,
                                        const TissueContactState& contact, double time, Vessel& out,
                                        VesselTruth& truth) const {
  const bool artery = isArtery(vessel);
  out.active = false;
  out.vein = !artery;
  out.label = artery ? kArteryLabel : static_cast<std::uint8_t>(vessel + 1);
  out.collapsed = false;
  truth = VesselTruth{};
  double t = 0.0;
  if (!solveCrossing(vessel, T_B_P.position, R.col(0), &t)) return;
  if (!artery && !phantom_.veinExists(vessel, t)) return;
  VesselFrame frame = artery ? phantom_.arteryFrame(t) : phantom_.veinFrame(vessel, t);
  if (artery) frame.radius = phantom_.arteryRadiusAt(time);
  truth.present = true;
  truth.t = t;
  truth.rest_center_B = frame.center;
  truth.rest_radius = frame.radius;

  const Eigen::Vector3d c_P = R.transpose() * (frame.center - T_B_P.position);
  const double y = c_P.y();
  const double d = axialIndentation(y);
  double scale = 1.0, offset = 0.0;
  const Eigen::Vector3d face = T_B_P.position + R.col(1) * y;
  columnMapping(face, R.col(2), d, &scale, &offset);
  const double z = (c_P.z() + d - offset) / scale;  // displaced centre's image depth
  out.y0 = y;
  out.z0 = z;
  truth.center_B = T_B_P.position + R * Eigen::Vector3d(0.0, y, z);
  truth.center_px = geometry_.probeToPixel(Eigen::Vector3d(0.0, y, z));

  // Section axes: e_c along the probe axis ⟂ tangent (the compression), e_w = T × e_c.
  const Eigen::Vector3d tangent = R.transpose() * frame.tangent;
  Eigen::Vector3d e_c = Eigen::Vector3d::UnitZ() - tangent.z() * tangent;
  if (e_c.norm() < 1e-6) return;  // vessel along the probe axis: no section in this plane
  e_c.normalize();
  const Eigen::Vector3d e_w = tangent.cross(e_c);
  out.w = Eigen::Vector2d(e_w.y(), e_w.z());
  out.c = Eigen::Vector2d(e_c.y(), e_c.z());
  const double obliquity = std::max(std::abs(tangent.x()), 1e-3);  // section → plane area factor

  const double r0 = frame.radius;
  truth.pressure_ratio = pressureRatio(contact, y, z);
  const double load = contact.normal_force * truth.pressure_ratio;  // N, the force the vessel feels
  double collapse = 0.0;
  double clot_open = 0.0;  // section fraction the clot fills
  if (artery) {
    collapse = std::min(kArteryMaxFlattening, load / phantom_.spec().artery.collapse_force);
  } else {
    const double collapse_force = phantom_.collapseForce(vessel);
    collapse = std::min(1.0, load / collapse_force);
    const Phantom::Thrombus thrombus = phantom_.thrombusAt(vessel, t);
    truth.thrombosed = thrombus.present;
    truth.residual_open = thrombus.residual_open;
    truth.compliance = thrombus.compliance;
    truth.least_open = thrombus.leastOpen();
    if (thrombus.present) {
      const double yielded = std::min(1.0, load / (kClotYieldRatio * collapse_force));
      clot_open = thrombus.residual_open * (1.0 - thrombus.compliance * yielded);
      collapse = std::min(collapse, maxCollapse(clot_open));
    }
  }
  truth.collapse = collapse;
  out.A = r0 * (1.0 + kVeinWidening * collapse);
  out.B = r0 * (1.0 - collapse);
  out.wall = artery ? kArteryWall : kWallThickness;
  out.collapsed = !artery && collapse >= kCollapsedWallCollapse;
  truth.area = kPi * out.A * out.B / obliquity;
  truth.rest_area = kPi * r0 * r0 / obliquity;
  out.clot = truth.thrombosed && clot_open > 0.0;
  if (out.clot) {
    const double k = std::sqrt(std::min(1.0, clot_open * r0 * r0 / (out.A * out.B)));
    out.clot_scale = k;
    out.clot_offset = kClotWallOffset * (1.0 - k) * out.B;  // towards the deep wall (+e_c)
  }

  // Bounding box of the outer section in the image: q = M⁻¹ diag(A + wall, B + wall) u, |u| ≤ 1.
  Eigen::Matrix2d M;
  M.row(0) = out.w.transpose();
  M.row(1) = out.c.transpose();
  if (std::abs(M.determinant()) < 1e-9) return;
  const Eigen::Matrix2d E = M.inverse() *
                            Eigen::Vector2d(out.A + out.wall, out.B + out.wall).asDiagonal();
  const double half_y = E.row(0).norm();
  const double half_z = E.row(1).norm();
  const double col_c = (y + 0.5 * geometry_.footprint) / geometry_.colSpacing();
  const double row_c = z / geometry_.rowSpacing();
  out.col0 = std::max(0, static_cast<int>(std::floor(col_c - half_y / geometry_.colSpacing())) - 1);
  out.col1 = std::min(geometry_.width - 1,
                      static_cast<int>(std::ceil(col_c + half_y / geometry_.colSpacing())) + 1);
  out.row0 = std::max(0, static_cast<int>(std::floor(row_c - half_z / geometry_.rowSpacing())) - 1);
  out.row1 = std::min(geometry_.height - 1,
                      static_cast<int>(std::ceil(row_c + half_z / geometry_.rowSpacing())) + 1);
  out.active = out.col0 <= out.col1 && out.row0 <= out.row1;
  int spanned = 0, coupled = 0;
  for (int c = out.col0; c <= out.col1; ++c) {
    ++spanned;
    coupled += columns_[c].coupled ? 1 : 0;
  }
  truth.coupled = spanned > 0 ? static_cast<double>(coupled) / spanned : 0.0;
  const bool centre_in_image = row_c >= 0.0 && row_c <= geometry_.height - 1 && col_c >= 0.0 &&
                               col_c <= geometry_.width - 1;
  truth.visible = contact.in_contact && centre_in_image &&
                  columns_[std::min(geometry_.width - 1, std::max(0, static_cast<int>(std::lround(col_c))))].coupled;
}

void UltrasoundSimulator::simulate(const Pose& T_B_P, const TissueContactState& contact,
                                   UltrasoundFrame& frame, double time) {
  simulate(T_B_P, Pose{}, contact, frame, time);
}

void UltrasoundSimulator::simulate(const Pose& T_B_P, const Pose& T_B_A,
                                   const TissueContactState& contact, UltrasoundFrame& frame,
                                   double time) {
  const int vein_count = phantom_.veinCount();
  if (frame.width != geometry_.width || frame.height != geometry_.height ||
      static_cast<int>(frame.veins.size()) != vein_count) {
    frame.resize(geometry_.width, geometry_.height, vein_count);
  }
  frame.T_B_P = T_B_P;
  frame.time = time;
  frame.in_contact = contact.in_contact;
  frame.contact_force = contact.normal_force;
  std::fill(frame.veins.begin(), frame.veins.end(), VesselTruth{});
  std::fill(frame.vein_pixels.begin(), frame.vein_pixels.end(), 0);
  frame.vein = VesselTruth{};
  frame.artery = VesselTruth{};
  frame.mask_pixels = 0;
  frame.mask_centroid_px.setZero();
  frame.mask_centroid_B.setZero();
  frame.coupled_fraction = 0.0;
  std::fill(frame.mask.begin(), frame.mask.end(), std::uint8_t{0});
  std::fill(frame.labels.begin(), frame.labels.end(), std::uint8_t{0});
  std::fill(frame.collapsed_walls.begin(), frame.collapsed_walls.end(), std::uint8_t{0});
  std::fill(frame.column_coupled.begin(), frame.column_coupled.end(), std::uint8_t{0});
  if (!contact.in_contact) {
    std::fill(frame.image.begin(), frame.image.end(), std::uint8_t{0});
    return;
  }
  // The probe in the phantom's frame A (T_A_P = T_B_A⁻¹·T_B_P): the one place the patient's pose
  // applies. The anatomy's truth comes back into B below.
  const PhantomPose phantom{T_B_A};  // the pose alone: the frame does not depend on the twist
  const bool moved = !phantom.atRest();
  Pose probe = T_B_P;
  if (moved) {
    const Eigen::Quaterniond q_A_B = T_B_A.orientation.conjugate();
    probe.position = q_A_B * (T_B_P.position - T_B_A.position);
    probe.orientation = (q_A_B * T_B_P.orientation).normalized();
  }
  const Eigen::Matrix3d R = probe.orientation.toRotationMatrix();
  prepareColumns(probe, R, contact);
  for (int vessel = 0; vessel <= vein_count; ++vessel) {
    VesselTruth& truth = vessel < vein_count ? frame.veins[vessel] : frame.artery;
    prepareVessel(vessel, probe, R, contact, time, vessels_[vessel], truth);
    if (moved && truth.present) {
      truth.center_B = phantom.toWorld(truth.center_B);
      truth.rest_center_B = phantom.toWorld(truth.rest_center_B);
    }
  }
  frame.vein = frame.veins[0];
  int coupled = 0;
  for (int c = 0; c < geometry_.width; ++c) {
    frame.column_coupled[c] = columns_[c].coupled ? 1 : 0;
    coupled += frame.column_coupled[c];
  }
  frame.coupled_fraction = static_cast<double>(coupled) / geometry_.width;
  render(frame);
  convolve();
  compress(frame);
  if (frame.mask_pixels > 0) {
    frame.mask_centroid_B =
        geometry_.pixelToBase(T_B_P, frame.mask_centroid_px.x(), frame.mask_centroid_px.y());
  }
}

void UltrasoundSimulator::render(UltrasoundFrame& frame) {
  const int W = geometry_.width;
  const int H = geometry_.height;
  const double dz = geometry_.rowSpacing();
  const double dy = geometry_.colSpacing();
  const float speckle = static_cast<float>(params_.speckle);
  const float coherent = 1.0f - speckle;
  for (int c = 0; c < W; ++c) {
    column_transmission_[c] = columns_[c].fade;
    corner_cache_[c].valid = false;
  }
  double sum_row = 0.0, sum_col = 0.0;
  int mask_count = 0;

  last_echo_row_ = -1;
  for (int r = 0; r < H; ++r) {
    const double z = r * dz;
    const float tgc = row_tgc_[r];
    float* re_row = field_re_.data() + static_cast<std::size_t>(r) * W;
    float* im_row = field_im_.data() + static_cast<std::size_t>(r) * W;
    std::uint8_t* mask_row = frame.mask.data() + static_cast<std::size_t>(r) * W;
    std::uint8_t* label_row = frame.labels.data() + static_cast<std::size_t>(r) * W;
    std::uint8_t* wall_row = frame.collapsed_walls.data() + static_cast<std::size_t>(r) * W;
    for (int c = 0; c < W; ++c) {
      const Column& col = columns_[c];
      if (!col.coupled) {
        // Shadow: the face's reverberations between the transducer and the air under it.
        const float reverb = row_reverb_[r] * (1.0f - col.fade);
        if (reverb > 0.0f) {
          float sre, sim;
          scatterer(latticeHash(c, r, 7, seed_), &sre, &sim);
          re_row[c] = reverb * (0.7f + 0.3f * sre);
          im_row[c] = reverb * 0.3f * sim;
          last_echo_row_ = std::max(last_echo_row_, r);
        } else {
          re_row[c] = im_row[c] = 0.0f;
        }
        continue;
      }
      const double zeta = z * col.scale + col.offset;
      int tissue;
      if (zeta < 0.0) {
        tissue = kGel;
      } else if (zeta >= col.table) {
        tissue = zeta < col.table + kTableLine ? kTable : kBelowTable;
      } else if (zeta >= col.bone_entry && zeta < col.bone_exit) {
        tissue = zeta < col.bone_entry + kBoneSurface ? kBone : kBoneInterior;
      } else if (zeta < params_.skin_thickness) {
        tissue = kSkin;
      } else if (zeta < col.fat_end) {
        tissue = (std::abs(zeta - col.septa[0]) < kSeptumHalf || std::abs(zeta - col.septa[1]) < kSeptumHalf)
                     ? kSepta
                     : kFat;
      } else if (zeta < col.fascia_end || std::abs(zeta - col.muscle_line) < kMuscleLineHalf) {
        tissue = kFascia;
      } else {
        tissue = kMuscle;
      }
      // Vessels: a lumen (blood or clot) anywhere wins over a wall.
      float wall_gain = 1.0f;
      int wall_tissue = -1;
      const Vessel* lumen_of = nullptr;
      bool in_clot = false;
      for (const Vessel& v : vessels_) {
        if (!v.active || r < v.row0 || r > v.row1 || c < v.col0 || c > v.col1) continue;
        const double ey = c * dy - 0.5 * geometry_.footprint - v.y0;
        const double ez = z - v.z0;
        const double aw = v.w.x() * ey + v.w.y() * ez;
        const double ac = v.c.x() * ey + v.c.y() * ez;
        const double outer_a = v.A + v.wall, outer_b = v.B + v.wall;
        if ((aw * aw) / (outer_a * outer_a) + (ac * ac) / (outer_b * outer_b) >= 1.0) continue;
        const bool lumen = v.B > 0.0 && (aw * aw) / (v.A * v.A) + (ac * ac) / (v.B * v.B) < 1.0;
        if (lumen) {
          lumen_of = &v;
          if (v.clot) {
            const double ka = v.clot_scale * v.A, kb = v.clot_scale * v.B;
            const double cc = ac - v.clot_offset;
            in_clot = (aw * aw) / (ka * ka) + (cc * cc) / (kb * kb) < 1.0;
          }
          break;
        }
        if (wall_tissue < 0) {
          // Specular wall: brightest where its normal is along the beam (top and bottom).
          const double nw = aw / (outer_a * outer_a), nc = ac / (outer_b * outer_b);
          const double along_beam = (nc * nc) / (nw * nw + nc * nc + 1e-30);
          wall_gain = static_cast<float>(0.35 + 0.65 * along_beam);
          wall_tissue = v.vein ? kWall : kArteryWall;
          if (v.collapsed) wall_row[c] = 1;
        }
      }
      if (lumen_of != nullptr) {
        tissue = in_clot ? kClot : kBlood;
        label_row[c] = lumen_of->label;
        if (lumen_of->vein) {
          mask_row[c] = 1;
          ++frame.vein_pixels[lumen_of->label - 1];
          ++mask_count;
          sum_row += r;
          sum_col += c;
        }
      } else if (wall_tissue >= 0) {
        tissue = wall_tissue;
      }
      const bool wall = tissue == kWall || tissue == kArteryWall;
      float amplitude = echo_[tissue] * (tissue == kBone ? col.bone_gain : wall ? wall_gain : 1.0f);
      if (amplitude > 0.0f) {
        const Eigen::Vector3d xi = col.lattice0 + zeta * col.lattice_step;
        float re, im;
        scattererAt(xi, corner_cache_[c], &re, &im);
        re = speckle * re + coherent;
        im = speckle * im;
        if (tissue == kMuscle) {
          const std::uint64_t h = latticeHash(floorInt(xi.x() / kFibreCells), floorInt(xi.y() / kFibreCells),
                                              floorInt(xi.z() / kFibreCells), ~seed_);
          if ((h >> 40) * 0x1.0p-24 > kFibreThreshold) amplitude = echo_[kFibre];
        }
        const float gain = amplitude * column_transmission_[c] * tgc;
        re_row[c] = gain * re;
        im_row[c] = gain * im;
        last_echo_row_ = r;
      } else {
        re_row[c] = im_row[c] = 0.0f;
      }
      column_transmission_[c] *= step_transmission_[tissue];
    }
  }
  frame.mask_pixels = mask_count;
  if (mask_count > 0) frame.mask_centroid_px = Eigen::Vector2d(sum_row / mask_count, sum_col / mask_count);
}

void UltrasoundSimulator::convolve() {
  const int W = geometry_.width;
  const int H = geometry_.height;
  // Rows below the last echo (and its axial spread) stay zero: skip them.
  const int rows = std::min(H, last_echo_row_ + axial_half_ + 1);
  std::fill(field_re_.begin() + static_cast<std::ptrdiff_t>(rows) * W, field_re_.end(), 0.0f);
  std::fill(field_im_.begin() + static_cast<std::ptrdiff_t>(rows) * W, field_im_.end(), 0.0f);
  // Axial pass (rows combined), field → scratch.
  for (int r = 0; r < rows; ++r) {
    float* out_re = scratch_re_.data() + static_cast<std::size_t>(r) * W;
    float* out_im = scratch_im_.data() + static_cast<std::size_t>(r) * W;
    std::fill(out_re, out_re + W, 0.0f);
    std::fill(out_im, out_im + W, 0.0f);
    for (int k = -axial_half_; k <= axial_half_; ++k) {
      const int rr = r + k;
      if (rr < 0 || rr >= H) continue;
      const float w = axial_kernel_[k + axial_half_];
      const float* in_re = field_re_.data() + static_cast<std::size_t>(rr) * W;
      const float* in_im = field_im_.data() + static_cast<std::size_t>(rr) * W;
      for (int c = 0; c < W; ++c) {
        out_re[c] += w * in_re[c];
        out_im[c] += w * in_im[c];
      }
    }
  }
  // Lateral pass (depth-dependent kernel), scratch → field.
  for (int r = 0; r < rows; ++r) {
    const float* in_re = scratch_re_.data() + static_cast<std::size_t>(r) * W;
    const float* in_im = scratch_im_.data() + static_cast<std::size_t>(r) * W;
    float* out_re = field_re_.data() + static_cast<std::size_t>(r) * W;
    float* out_im = field_im_.data() + static_cast<std::size_t>(r) * W;
    std::fill(out_re, out_re + W, 0.0f);
    std::fill(out_im, out_im + W, 0.0f);
    const int half = lateral_half_[r];
    const float* kernel = lateral_kernels_.data() + static_cast<std::size_t>(r) * lateral_stride_;
    for (int k = -half; k <= half; ++k) {
      const float w = kernel[k + half];
      const int c0 = std::max(0, -k);
      const int c1 = std::min(W, W - k);
      for (int c = c0; c < c1; ++c) {
        out_re[c] += w * in_re[c + k];
        out_im[c] += w * in_im[c + k];
      }
    }
  }
}

void UltrasoundSimulator::compress(UltrasoundFrame& frame) const {
  // White at kWhiteDb above unit (muscle) power; dynamic_range_db down to black.
  constexpr float kWhiteDb = 30.0f;
  const float range = static_cast<float>(params_.dynamic_range_db);
  const float lift = static_cast<float>(gain_db_) - kWhiteDb + range;
  const float to_grey = 255.0f / range;
  const std::size_t n = frame.image.size();
  for (std::size_t i = 0; i < n; ++i) {
    const float power = field_re_[i] * field_re_[i] + field_im_[i] * field_im_[i];
    float grey = 0.0f;
    if (power > 1e-30f) grey = (fastDb(power) + lift) * to_grey;
    frame.image[i] = static_cast<std::uint8_t>(std::min(255.0f, std::max(0.0f, grey)) + 0.5f);
  }
}

Pose placeProbe(const TissueContact& tissue, const Eigen::Vector3d& skin_point,
                const Eigen::Vector3d& axis, const Eigen::Vector3d& scan_direction, double force,
                TissueContactState& contact) {
  if (!(force >= 0.0) || !std::isfinite(force)) {
    throw std::invalid_argument("placeProbe: force must be a non-negative number of N, got " +
                                std::to_string(force));
  }
  const Eigen::Vector3d z = axis.normalized();
  Eigen::Vector3d x = scan_direction - scan_direction.dot(z) * z;
  if (x.norm() < 1e-9) throw std::invalid_argument("placeProbe: scan direction parallel to the probe axis");
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R;
  R << x, y, z;
  const Vector6d rest = Vector6d::Zero();
  // Below `force` by how much: the deepest penetration (≤ 0) before contact, the force shortfall
  // in contact. It grows monotonically with the push along z: bisection.
  const auto shortfall = [&](double push) {
    tissue.compute(skin_point + push * z, R, rest, contact);
    if (contact.in_contact) return contact.normal_force - force;
    return *std::max_element(contact.point_indentation.begin(), contact.point_indentation.end());
  };
  double lo = -0.02, hi = 0.05;
  for (int i = 0; i < 100 && hi - lo > 1e-12; ++i) {
    const double mid = 0.5 * (lo + hi);
    (shortfall(mid) < 0.0 ? lo : hi) = mid;
  }
  Pose pose;
  pose.position = skin_point + hi * z;
  pose.orientation = Eigen::Quaterniond(R).normalized();
  tissue.compute(pose.position, R, rest, contact);
  return pose;
}

Pose placeProbeOnOraclePath(const Phantom& phantom, const TissueContact& tissue, double s,
                            double force, double lateral, TissueContactState& contact) {
  if (!(s >= 0.0 && s <= 1.0)) {
    throw std::invalid_argument("placeProbeOnOraclePath: s must be in [0, 1], got " + std::to_string(s));
  }
  constexpr int kPathPoints = 401;
  const OraclePath path = phantom.oraclePath(kPathPoints);
  const auto upper = std::upper_bound(path.s.begin(), path.s.end(), s);
  const int k = std::min(static_cast<int>(upper - path.s.begin()) - 1, kPathPoints - 2);
  const double b = (s - path.s[k]) / (path.s[k + 1] - path.s[k]);
  Eigen::Vector3d point = (1.0 - b) * path.points[k] + b * path.points[k + 1];
  Eigen::Vector3d axis = ((1.0 - b) * path.axes[k] + b * path.axes[k + 1]).normalized();
  const Eigen::Vector3d tangent = path.points[k + 1] - path.points[k];
  if (lateral != 0.0) {
    point += lateral * axis.cross(tangent - tangent.dot(axis) * axis).normalized();
    point.z() = phantom.surfaceHeight(point.x(), point.y());
    axis = -phantom.surfaceNormal(point.x(), point.y());
  }
  return placeProbe(tissue, point, axis, tangent, force, contact);
}

}  // namespace robdvt
