#include "robdvt/sim/phantom.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <string>
#include <limits>
#include <random>
#include <stdexcept>
#include <utility>

namespace robdvt {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kArcTableIntervals = 1024;
constexpr double kOracleTolerance = 1e-12;  // m, fixed-point step at which the oracle solve stops
constexpr int kOracleMaxIterations = 500;
constexpr std::size_t kMaxHeightfieldNodes = std::size_t{1} << 26;

double clamp01(double t) { return std::min(1.0, std::max(0.0, t)); }

// Uniform double in [0, 1) from the top 53 bits (independent of the standard library's distributions).
double uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

double uniform(std::mt19937_64& rng, double lo, double hi) { return lo + (hi - lo) * uniform01(rng); }

std::string shortNumber(double value) {
  std::ostringstream out;
  out << std::setprecision(3) << value;
  return out.str();
}

}  // namespace

// ------------------------------------------------------------------ construction

Phantom Phantom::fromFile(const std::string& path) { return Phantom(loadPhantomSpec(path)); }

Phantom Phantom::fromYaml(const std::string& yaml_text, const std::string& source_name) {
  return Phantom(parsePhantomSpec(yaml_text, source_name));
}

Phantom::Phantom(PhantomSpec spec) : spec_(std::move(spec)) {
  validatePhantomSpec(spec_, spec_.name);
  const PhantomArmSpec& arm = spec_.arm;
  origin_ = Eigen::Vector3d(arm.origin[0], arm.origin[1], arm.origin[2]);
  const double yaw = arm.yaw_deg * kPi / 180.0;
  axis_ = Eigen::Vector3d(std::cos(yaw), std::sin(yaw), 0.0);
  lateral_ = Eigen::Vector3d(-std::sin(yaw), std::cos(yaw), 0.0);
  length_ = arm.length;
  radius0_ = arm.radius[0];
  taper_ = (arm.radius[1] - arm.radius[0]) / arm.length;
  cap0_ = kCapRatio * arm.radius[0];
  cap1_ = kCapRatio * arm.radius[1];
  flatten_ = arm.flatten;

  // Fillet circle of radius ρ tangent to the table (centre height ρ) and to the ellipse
  // (cos θ, f sin θ) from outside: its centre is the ellipse point moved by ρ along the outward
  // normal (f cos θ, sin θ)/D. Solve f sin θ + ρ sin θ / D(θ) = ρ by bisection (F(0) < 0 < F(π/2)).
  fillet_ = kFilletRatio * flatten_;
  const double f = flatten_;
  const double rho = fillet_;
  auto normalScale = [f](double theta) {
    return std::sqrt(f * f * std::cos(theta) * std::cos(theta) + std::sin(theta) * std::sin(theta));
  };
  double lo = 0.0;
  double hi = kPi / 2.0;
  for (int i = 0; i < 200 && hi - lo > 0.0; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (mid == lo || mid == hi) break;
    const double residual = f * std::sin(mid) + rho * std::sin(mid) / normalScale(mid) - rho;
    (residual < 0.0 ? lo : hi) = mid;
  }
  const double theta = 0.5 * (lo + hi);
  q_tangent_ = std::cos(theta);
  q_center_ = q_tangent_ + rho * f * std::cos(theta) / normalScale(theta);

  std::mt19937_64 rng(spec_.seed ^ kBumpSeedSalt);
  bumps_.reserve(static_cast<std::size_t>(arm.bumps.count));
  for (int i = 0; i < arm.bumps.count; ++i) {
    const double t = uniform01(rng);
    const double u = uniform(rng, -0.5, 0.5) * armRadius(t);
    const double amplitude = uniform(rng, 0.5, 1.0) * arm.bumps.amplitude;
    const Eigen::Vector3d centre = origin_ + axis_ * (t * length_) + lateral_ * u;
    bumps_.push_back(PhantomBump{centre.head<2>(), amplitude, arm.bumps.width});
  }

  std::mt19937_64 stiffness_rng(spec_.seed ^ kStiffnessSeedSalt);
  const auto drawWeights = [&stiffness_rng](auto& weights, auto& phases) {
    double total = 0.0;
    for (std::size_t k = 0; k < weights.size(); ++k) {
      weights[k] = uniform(stiffness_rng, 0.5, 1.0) / static_cast<double>(k + 1);
      phases[k] = uniform(stiffness_rng, 0.0, 2.0 * kPi);
      total += weights[k];
    }
    for (double& w : weights) w /= total;
  };
  drawWeights(along_weight_, along_phase_);
  drawWeights(around_weight_, around_phase_);
  if (!spec_.plant.ideal) {
    along_amplitude_ = spec_.tissue.variation.along;
    around_amplitude_ = spec_.tissue.variation.around;
  }

  for (int k = 0; k < 1 + static_cast<int>(spec_.other_veins.size()); ++k) {
    const PhantomVeinSpec& vein = k == 0 ? spec_.vein : spec_.other_veins[k - 1];
    VeinCourse course;
    course.depth = makeSpline(vein.depth);
    course.lateral = makeSpline(vein.lateral);
    course.radius = vein.radius;
    course.from = vein.from;
    course.to = vein.to;
    course.merge_length = vein.merge_length;
    veins_.push_back(course);
  }
  for (int k = 1; k < veinCount(); ++k) veins_[k].parent = veinIndex(veinSpec(k).merge_into);
  std::mt19937_64 pulse_rng(spec_.seed ^ kPulseSeedSalt);
  pulse_phase_ = uniform(pulse_rng, 0.0, 2.0 * kPi);
  checkClearances();

  // Cumulative arc length of the vein centre line, 3-point Gauss–Legendre per interval.
  vein_arc_table_.assign(kArcTableIntervals + 1, 0.0);
  const double gauss_offset = std::sqrt(0.6) / 2.0;
  const double gauss_nodes[3] = {0.5 - gauss_offset, 0.5, 0.5 + gauss_offset};
  const double gauss_weights[3] = {5.0 / 18.0, 8.0 / 18.0, 5.0 / 18.0};
  const double dt = 1.0 / kArcTableIntervals;
  for (int k = 0; k < kArcTableIntervals; ++k) {
    double segment = 0.0;
    for (int g = 0; g < 3; ++g) segment += gauss_weights[g] * veinVelocity(0, (k + gauss_nodes[g]) * dt).norm();
    vein_arc_table_[k + 1] = vein_arc_table_[k] + segment * dt;
  }
}

Phantom::CubicSpline Phantom::makeSpline(const std::vector<double>& values) {
  CubicSpline spline;
  spline.values = values;
  const std::size_t n = values.size();
  spline.second.assign(n, 0.0);
  if (n < 3) return spline;
  // Natural cubic spline on uniform knots (spacing h): tridiagonal system for interior second
  // derivatives, M[i-1] + 4 M[i] + M[i+1] = 6 (y[i-1] − 2 y[i] + y[i+1]) / h², solved by Thomas.
  const double h = 1.0 / static_cast<double>(n - 1);
  std::vector<double> diag(n, 4.0);
  std::vector<double> rhs(n, 0.0);
  for (std::size_t i = 1; i + 1 < n; ++i) rhs[i] = 6.0 * (values[i - 1] - 2.0 * values[i] + values[i + 1]) / (h * h);
  for (std::size_t i = 2; i + 1 < n; ++i) {
    const double w = 1.0 / diag[i - 1];
    diag[i] -= w;
    rhs[i] -= w * rhs[i - 1];
  }
  for (std::size_t i = n - 2; i >= 1; --i) {
    const double next = i + 2 < n ? spline.second[i + 1] : 0.0;
    spline.second[i] = (rhs[i] - next) / diag[i];
  }
  return spline;
}

double Phantom::CubicSpline::value(double t) const {
  const std::size_t n = values.size();
  if (n == 1) return values[0];
  const double h = 1.0 / static_cast<double>(n - 1);
  const double x = clamp01(t) / h;
  const std::size_t i = std::min(static_cast<std::size_t>(x), n - 2);
  const double b = x - static_cast<double>(i);  // in [0, 1]
  const double a = 1.0 - b;
  return a * values[i] + b * values[i + 1] +
         ((a * a * a - a) * second[i] + (b * b * b - b) * second[i + 1]) * h * h / 6.0;
}

double Phantom::CubicSpline::derivative(double t) const {
  const std::size_t n = values.size();
  if (n == 1 || t < 0.0 || t > 1.0) return 0.0;
  const double h = 1.0 / static_cast<double>(n - 1);
  const double x = t / h;
  const std::size_t i = std::min(static_cast<std::size_t>(x), n - 2);
  const double b = x - static_cast<double>(i);
  const double a = 1.0 - b;
  return (values[i + 1] - values[i]) / h +
         (-(3.0 * a * a - 1.0) * second[i] + (3.0 * b * b - 1.0) * second[i + 1]) * h / 6.0;
}

// ------------------------------------------------------------------ surface

double Phantom::armRadius(double t) const { return radius0_ + taper_ * length_ * t; }

double Phantom::filletStart(double t) const { return q_tangent_ * armRadius(t); }

double Phantom::footprintHalfWidth(double t) const { return q_center_ * armRadius(t); }

double Phantom::tOfPoint(const Eigen::Vector3d& p_B) const { return (p_B - origin_).dot(axis_) / length_; }

double Phantom::lateralOfPoint(const Eigen::Vector3d& p_B) const { return (p_B - origin_).dot(lateral_); }

void Phantom::sampleArm(double s, double u, ArmSample* out) const {
  *out = ArmSample{0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
  // Cap coordinate φ: 0 along the body, growing linearly to 1 at the end of each cap.
  double phi = 0.0;
  double phi_ds = 0.0;
  if (s < 0.0) {
    phi = -s / cap0_;
    phi_ds = -1.0 / cap0_;
  } else if (s > length_) {
    phi = (s - length_) / cap1_;
    phi_ds = 1.0 / cap1_;
  }
  if (phi >= q_center_) return;
  const double r = radius0_ + taper_ * s;  // stays > 0 here because |taper| < 0.5 and φ < q_center_
  const double v = u / r;
  const double q2 = phi * phi + v * v;
  if (q2 >= q_center_ * q_center_) return;
  // Normalised profile G(Q) with Q = q², and dG/dQ.
  double g = 0.0;
  double g_q2 = 0.0;
  if (q2 <= q_tangent_ * q_tangent_) {
    const double root = std::sqrt(1.0 - q2);
    g = flatten_ * root;
    g_q2 = -flatten_ / (2.0 * root);
  } else {
    const double q = std::sqrt(q2);
    const double w = q - q_center_;
    const double root = std::sqrt(fillet_ * fillet_ - w * w);
    g = fillet_ - root;
    g_q2 = (w / root) / (2.0 * q);
  }
  const double q2_s = 2.0 * phi * phi_ds - 2.0 * v * v * taper_ / r;
  const double q2_u = 2.0 * v / r;
  out->height = r * g;
  out->d_s = taper_ * g + r * g_q2 * q2_s;
  out->d_u = r * g_q2 * q2_u;
  out->mask = g / flatten_;
  out->mask_s = g_q2 * q2_s / flatten_;
  out->mask_u = g_q2 * q2_u / flatten_;
}

double Phantom::bumpSum(double x, double y, Eigen::Vector2d* gradient) const {
  double sum = 0.0;
  Eigen::Vector2d grad = Eigen::Vector2d::Zero();
  for (const PhantomBump& bump : bumps_) {
    const double dx = x - bump.center.x();
    const double dy = y - bump.center.y();
    const double inv_var = 1.0 / (bump.sigma * bump.sigma);
    const double value = bump.amplitude * std::exp(-0.5 * (dx * dx + dy * dy) * inv_var);
    sum += value;
    grad -= value * inv_var * Eigen::Vector2d(dx, dy);
  }
  if (gradient != nullptr) *gradient = grad;
  return sum;
}

double Phantom::surfaceHeight(double x, double y) const {
  const double dx = x - origin_.x();
  const double dy = y - origin_.y();
  ArmSample arm;
  sampleArm(dx * axis_.x() + dy * axis_.y(), dx * lateral_.x() + dy * lateral_.y(), &arm);
  if (arm.mask <= 0.0) return origin_.z();
  return origin_.z() + arm.height + arm.mask * bumpSum(x, y, nullptr);
}

Eigen::Vector2d Phantom::surfaceGradient(double x, double y) const {
  const double dx = x - origin_.x();
  const double dy = y - origin_.y();
  ArmSample arm;
  sampleArm(dx * axis_.x() + dy * axis_.y(), dx * lateral_.x() + dy * lateral_.y(), &arm);
  if (arm.mask <= 0.0) return Eigen::Vector2d::Zero();
  Eigen::Vector2d bump_gradient;
  const double bumps = bumpSum(x, y, &bump_gradient);
  const Eigen::Vector2d a = axis_.head<2>();
  const Eigen::Vector2d n = lateral_.head<2>();
  return arm.d_s * a + arm.d_u * n + bumps * (arm.mask_s * a + arm.mask_u * n) + arm.mask * bump_gradient;
}

Eigen::Vector3d Phantom::surfaceNormal(double x, double y) const {
  const Eigen::Vector2d g = surfaceGradient(x, y);
  return Eigen::Vector3d(-g.x(), -g.y(), 1.0).normalized();
}

bool Phantom::onArm(double x, double y) const {
  const double dx = x - origin_.x();
  const double dy = y - origin_.y();
  ArmSample arm;
  sampleArm(dx * axis_.x() + dy * axis_.y(), dx * lateral_.x() + dy * lateral_.y(), &arm);
  return arm.mask > 0.0;
}

Eigen::Vector3d Phantom::armAxisPoint(double t) const {
  const Eigen::Vector3d p = origin_ + axis_ * (t * length_);
  return Eigen::Vector3d(p.x(), p.y(), surfaceHeight(p.x(), p.y()));
}

double Phantom::stiffnessScale(double x, double y) const {
  const Eigen::Vector3d p(x, y, origin_.z());
  const double t = clamp01(tOfPoint(p));
  const double v = std::min(1.0, std::max(-1.0, lateralOfPoint(p) / armRadius(t)));
  double along = 0.0;
  for (std::size_t k = 0; k < along_weight_.size(); ++k) {
    along += along_weight_[k] * std::cos(2.0 * kPi * static_cast<double>(k + 1) * t + along_phase_[k]);
  }
  double around = 0.0;
  for (std::size_t k = 0; k < around_weight_.size(); ++k) {
    around += around_weight_[k] * std::cos(kPi * static_cast<double>(k + 1) * v + around_phase_[k]);
  }
  return 1.0 + along_amplitude_ * along + around_amplitude_ * around;
}

// ------------------------------------------------------------------ anatomy

int Phantom::veinIndex(const std::string& id) const {
  for (int k = 0; k < veinCount(); ++k) {
    if (veinSpec(k).id == id) return k;
  }
  return -1;
}

bool Phantom::veinExists(int k, double t) const {
  const double tc = clamp01(t);
  return tc >= veins_[k].from && tc <= veins_[k].to;
}

Phantom::CourseSample Phantom::course(int k, double t) const {
  const double tc = clamp01(t);
  const VeinCourse& vein = veins_[k];
  CourseSample own{vein.depth.value(tc), vein.lateral.value(tc), vein.radius, vein.depth.derivative(tc),
                   vein.lateral.derivative(tc)};
  if (vein.parent < 0 || tc >= vein.from + vein.merge_length) return own;
  // Merging: parent + w·(own − parent), w = smoothstep of the way through the merge.
  const CourseSample parent = course(vein.parent, tc);
  const double x = std::max(0.0, (tc - vein.from) / vein.merge_length);
  const double w = x * x * (3.0 - 2.0 * x);
  const double w_rate = 6.0 * x * (1.0 - x) / vein.merge_length;
  CourseSample blend;
  blend.depth = parent.depth + w * (own.depth - parent.depth);
  blend.lateral = parent.lateral + w * (own.lateral - parent.lateral);
  blend.radius = parent.radius + w * (own.radius - parent.radius);
  blend.depth_rate = parent.depth_rate + w_rate * (own.depth - parent.depth) + w * (own.depth_rate - parent.depth_rate);
  blend.lateral_rate =
      parent.lateral_rate + w_rate * (own.lateral - parent.lateral) + w * (own.lateral_rate - parent.lateral_rate);
  return blend;
}

double Phantom::veinDepth(int k, double t) const { return course(k, t).depth; }

double Phantom::veinLateral(int k, double t) const { return course(k, t).lateral; }

double Phantom::veinRadius(int k, double t) const { return course(k, t).radius; }

Eigen::Vector2d Phantom::veinPlanPoint(int k, double t) const {
  const double tc = clamp01(t);
  return (origin_ + axis_ * (tc * length_) + lateral_ * veinLateral(k, tc)).head<2>();
}

Eigen::Vector3d Phantom::veinCenter(int k, double t) const {
  const double tc = clamp01(t);
  const CourseSample c = course(k, tc);
  const Eigen::Vector2d p = (origin_ + axis_ * (tc * length_) + lateral_ * c.lateral).head<2>();
  return Eigen::Vector3d(p.x(), p.y(), surfaceHeight(p.x(), p.y()) - c.depth);
}

Eigen::Vector3d Phantom::veinVelocity(int k, double t) const {
  const double tc = clamp01(t);
  const CourseSample c = course(k, tc);
  const Eigen::Vector2d p = (origin_ + axis_ * (tc * length_) + lateral_ * c.lateral).head<2>();
  const Eigen::Vector2d plan_rate = (axis_ * length_ + lateral_ * c.lateral_rate).head<2>();
  const double z_rate = surfaceGradient(p.x(), p.y()).dot(plan_rate) - c.depth_rate;
  return Eigen::Vector3d(plan_rate.x(), plan_rate.y(), z_rate);
}

Eigen::Vector3d Phantom::veinTangent(int k, double t) const { return veinVelocity(k, t).normalized(); }

VesselFrame Phantom::veinFrame(int k, double t) const {
  VesselFrame frame;
  frame.center = veinCenter(k, t);
  frame.tangent = veinTangent(k, t);
  frame.lateral = Eigen::Vector3d::UnitZ().cross(frame.tangent).normalized();
  frame.up = frame.tangent.cross(frame.lateral);
  frame.radius = veinRadius(k, t);
  return frame;
}

Phantom::Thrombus Phantom::thrombusAt(int k, double t) const {
  Thrombus found;
  const std::string& id = veinSpec(k).id;
  for (const PhantomThrombusSpec& thrombus : spec_.thrombi) {
    const bool in_vein = thrombus.vein.empty() ? k == 0 : thrombus.vein == id;
    if (!in_vein || t < thrombus.from || t > thrombus.to) continue;
    Thrombus here{true, thrombus.residual_open, thrombus.compliance};
    if (!found.present || here.leastOpen() > found.leastOpen()) found = here;
  }
  return found;
}

double Phantom::arteryRadiusAt(double time) const {
  const PhantomArterySpec& artery = spec_.artery;
  return artery.radius * (1.0 + artery.pulse * std::sin(2.0 * kPi * artery.heart_rate_bpm / 60.0 * time + pulse_phase_));
}

double Phantom::couplingGap(double x, double y) const {
  double gap = -1.0;
  const Eigen::Vector3d p(x, y, origin_.z());
  const double t = tOfPoint(p);
  const double u = lateralOfPoint(p);
  for (const PhantomCouplingLossSpec& patch : spec_.coupling_loss) {
    if (t >= patch.from && t <= patch.to && u >= patch.lateral[0] && u <= patch.lateral[1]) {
      gap = std::max(gap, patch.gap);
    }
  }
  return gap;
}

void Phantom::checkClearances() const {
  constexpr int kSamples = 401;
  const auto fail = [this](const std::string& what) {
    throw PhantomSpecError(spec_.name + ": " + what);
  };
  const auto name = [](int k) { return k == 0 ? std::string("vein") : "other_veins[" + std::to_string(k - 1) + "]"; };
  const double artery_radius = spec_.artery.radius * (1.0 + spec_.artery.pulse);
  for (int i = 0; i < kSamples; ++i) {
    const double t = static_cast<double>(i) / (kSamples - 1);
    const Eigen::Vector3d artery = arteryCenter(t);
    for (int a = 0; a < veinCount(); ++a) {
      if (!veinExists(a, t)) continue;
      const Eigen::Vector3d centre = veinCenter(a, t);
      const double radius = veinRadius(a, t);
      const double gap = (centre - artery).norm() - radius - artery_radius;
      if (gap < kVesselClearance) {
        fail("field '" + name(a) + "': the vein comes within " + shortNumber(gap * 1e3) +
             " mm of the artery's wall at t=" + shortNumber(t) + " (they must stay " +
             shortNumber(kVesselClearance * 1e3) + " mm apart)");
      }
      for (int b = a + 1; b < veinCount(); ++b) {
        if (!veinExists(b, t)) continue;
        const VeinCourse& later = veins_[b];
        const bool merging = later.parent == a && t <= later.from + later.merge_length;
        if (merging) continue;
        const double wall = (centre - veinCenter(b, t)).norm() - radius - veinRadius(b, t);
        if (wall < kVesselClearance) {
          fail("field '" + name(b) + "': the vein comes within " + shortNumber(wall * 1e3) + " mm of " + name(a) +
               "'s wall at t=" + shortNumber(t) + " (veins stay " + shortNumber(kVesselClearance * 1e3) +
               " mm apart outside a merge)");
        }
      }
    }
  }
}

Eigen::Vector3d Phantom::arteryCenter(double t) const {
  return veinCenter(t) + lateral_ * spec_.artery.lateral_from_vein -
         Eigen::Vector3d::UnitZ() * spec_.artery.depth_from_vein;
}

VesselFrame Phantom::arteryFrame(double t) const {
  VesselFrame frame = veinFrame(t);
  frame.center = arteryCenter(t);
  frame.radius = spec_.artery.radius;
  return frame;
}

double Phantom::veinArcLength(double t) const {
  const double x = clamp01(t) * kArcTableIntervals;
  const int k = std::min(static_cast<int>(x), kArcTableIntervals - 1);
  const double b = x - k;
  return (1.0 - b) * vein_arc_table_[k] + b * vein_arc_table_[k + 1];
}

double Phantom::veinTAtArcLength(double arc) const {
  const double target = std::min(vein_arc_table_.back(), std::max(0.0, arc));
  const auto upper = std::lower_bound(vein_arc_table_.begin() + 1, vein_arc_table_.end(), target);
  const int k = static_cast<int>(upper - vein_arc_table_.begin()) - 1;
  const double span = vein_arc_table_[k + 1] - vein_arc_table_[k];
  const double b = span > 0.0 ? (target - vein_arc_table_[k]) / span : 0.0;
  return (k + b) / kArcTableIntervals;
}

double Phantom::thrombusResidualOpen(double t) const {
  const Thrombus thrombus = thrombusAt(0, t);
  return thrombus.present ? thrombus.residual_open : 1.0;
}

// ------------------------------------------------------------------ oracle path

OraclePath Phantom::oraclePath(int n) const {
  if (n < 2) throw std::invalid_argument("oraclePath: need at least 2 points, got " + std::to_string(n));
  OraclePath path;
  path.points.reserve(n);
  path.axes.reserve(n);
  path.s.reserve(n);
  path.vein_t.reserve(n);
  const double t0 = spec_.stickers.start;
  const double t1 = spec_.stickers.end;
  for (int i = 0; i < n; ++i) {
    const double t = t0 + (t1 - t0) * static_cast<double>(i) / static_cast<double>(n - 1);
    const Eigen::Vector3d vein = veinCenter(t);
    Eigen::Vector2d plan = vein.head<2>();
    for (int iteration = 0; iteration < kOracleMaxIterations; ++iteration) {
      const Eigen::Vector3d normal = surfaceNormal(plan.x(), plan.y());
      const double distance = (surfaceHeight(plan.x(), plan.y()) - vein.z()) / normal.z();
      const Eigen::Vector2d next = vein.head<2>() + distance * normal.head<2>();
      const double step = (next - plan).norm();
      plan = next;
      if (step < kOracleTolerance) break;
    }
    const Eigen::Vector3d point(plan.x(), plan.y(), surfaceHeight(plan.x(), plan.y()));
    const Eigen::Vector3d axis = -surfaceNormal(plan.x(), plan.y());
    const Eigen::Vector3d offset = vein - point;
    path.max_residual = std::max(path.max_residual, (offset - offset.dot(axis) * axis).norm());
    path.points.push_back(point);
    path.axes.push_back(axis);
    path.vein_t.push_back(t);
  }
  path.s.push_back(0.0);
  for (int i = 1; i < n; ++i) path.s.push_back(path.s.back() + (path.points[i] - path.points[i - 1]).norm());
  const double total = path.s.back();
  for (double& s : path.s) s /= total;
  return path;
}

// ------------------------------------------------------------------ heightfield

HeightfieldGrid Phantom::heightfield(double cell_size) const {
  if (!(cell_size > 0.0) || !std::isfinite(cell_size)) {
    throw std::invalid_argument("heightfield: cell size must be positive, got " + std::to_string(cell_size));
  }
  // Footprint in arm coordinates: s over both caps, |u| up to the fillet's reach at the widest end.
  const double s_min = -cap0_ * q_center_;
  const double s_max = length_ + cap1_ * q_center_;
  const double u_max = q_center_ * std::max(radius0_ + taper_ * s_min, radius0_ + taper_ * s_max);
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector2d hi = -lo;
  for (double s : {s_min, s_max}) {
    for (double u : {-u_max, u_max}) {
      const Eigen::Vector2d corner = (origin_ + axis_ * s + lateral_ * u).head<2>();
      lo = lo.cwiseMin(corner);
      hi = hi.cwiseMax(corner);
    }
  }
  lo.array() -= kHeightfieldMargin;
  hi.array() += kHeightfieldMargin;

  HeightfieldGrid grid;
  grid.cell_size = cell_size;
  const double cols = std::ceil((hi.x() - lo.x()) / cell_size) + 1.0;
  const double rows = std::ceil((hi.y() - lo.y()) / cell_size) + 1.0;
  if (cols * rows > static_cast<double>(kMaxHeightfieldNodes)) {
    throw std::invalid_argument("heightfield: cell size " + std::to_string(cell_size) + " m gives " +
                                std::to_string(cols) + " x " + std::to_string(rows) + " nodes, too many");
  }
  grid.ncol = static_cast<int>(cols);
  grid.nrow = static_cast<int>(rows);
  grid.center = 0.5 * (lo + hi);
  grid.base_z = origin_.z();
  grid.size[0] = 0.5 * (grid.ncol - 1) * cell_size;
  grid.size[1] = 0.5 * (grid.nrow - 1) * cell_size;
  grid.size[3] = kHeightfieldBaseThickness;

  std::vector<double> elevation(static_cast<std::size_t>(grid.nrow) * grid.ncol);
  double top = 0.0;
  for (int r = 0; r < grid.nrow; ++r) {
    const double y = grid.center.y() - grid.size[1] + r * cell_size;
    for (int c = 0; c < grid.ncol; ++c) {
      const double x = grid.center.x() - grid.size[0] + c * cell_size;
      const double h = surfaceHeight(x, y) - origin_.z();
      elevation[static_cast<std::size_t>(r) * grid.ncol + c] = h;
      top = std::max(top, h);
    }
  }
  grid.size[2] = top;
  grid.data.resize(elevation.size());
  for (std::size_t i = 0; i < elevation.size(); ++i) grid.data[i] = static_cast<float>(elevation[i] / top);
  return grid;
}

void writeHeightfieldFile(const HeightfieldGrid& grid, const std::string& path) {
  std::ofstream file(path, std::ios::binary | std::ios::trunc);
  if (!file) throw std::runtime_error("cannot write heightfield file '" + path + "'");
  const std::int32_t header[2] = {grid.nrow, grid.ncol};
  file.write(reinterpret_cast<const char*>(header), sizeof(header));
  file.write(reinterpret_cast<const char*>(grid.data.data()),
             static_cast<std::streamsize>(grid.data.size() * sizeof(float)));
  if (!file) throw std::runtime_error("cannot write heightfield file '" + path + "'");
}

}  // namespace robdvt
