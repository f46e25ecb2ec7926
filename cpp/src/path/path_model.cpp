#include "robdvt/path/path_model.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>

#include "robdvt/path/path_model_validation.h"

namespace robdvt {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kClosestTolerance = 1e-9;  // m along the path: closest-point refinement stops

// sin(θ)/θ.
double sinc(double theta) {
  if (theta < 1e-4) return 1.0 - theta * theta / 6.0;
  return std::sin(theta) / theta;
}

// (θ·cos θ − sin θ)/θ³ = d(sinc)/dθ / θ, by its series where the direct form cancels.
double sincDerivativeOverTheta(double theta) {
  const double t2 = theta * theta;
  if (theta < 0.1) {
    return -1.0 / 3.0 + t2 * (1.0 / 30.0 + t2 * (-1.0 / 840.0 + t2 * (1.0 / 45360.0 - t2 / 3991680.0)));
  }
  return (theta * std::cos(theta) - std::sin(theta)) / (t2 * theta);
}

// Clamps s to [0, 1]; false if it is not finite.
bool clampS(double& s) {
  if (!std::isfinite(s)) return false;
  s = std::min(1.0, std::max(0.0, s));
  return true;
}

Eigen::Quaterniond conjugateTimes(const Eigen::Vector4d& e, const Eigen::Quaterniond& q) {
  return Eigen::Quaterniond(e[0], -e[1], -e[2], -e[3]) * q;
}

}  // namespace

void PathModel::KernelGroup::set(const PathKernelLayout& layout, const std::vector<double>& axis_major_weights) {
  count = layout.count;
  h = layout.h;
  theta = layout.theta;
  spacing = 1.0 / (count - 1);
  width = h / (spacing * spacing);
  radius = theta / std::sqrt(width);
  ratio_step = std::exp(-h);  // exp(−w·Δc²)
  weights.fill(0.0);
  for (int axis = 0; axis < 3; ++axis) {
    for (int i = 0; i < count; ++i) weights[3 * i + axis] = axis_major_weights[axis * count + i];
  }
}

void PathModel::KernelGroup::evaluate(double s, Eigen::Vector3d& a, Eigen::Vector3d& da, double& b,
                                      double& db) const noexcept {
  a.setZero();
  da.setZero();
  b = 0.0;
  db = 0.0;
  const auto add = [&](int i, double psi) {
    const double d = s - i * spacing;
    if (std::abs(d) > radius) return;  // the truncation, decided as the fitter does
    const double dpsi = -width * d * psi;
    const Eigen::Map<const Eigen::Vector3d> w(&weights[3 * i]);
    a += psi * w;
    da += dpsi * w;
    b += psi;
    db += dpsi;
  };
  // Candidate kernels, one spare on each side of the support.
  const int lo = std::max(0, static_cast<int>(std::ceil((s - radius) / spacing)) - 1);
  const int hi = std::min(count - 1, static_cast<int>(std::floor((s + radius) / spacing)) + 1);
  // ψ_i by recurrence outwards from the centre c nearest to s (three exp() per group, not one per
  // kernel): with d_i = s − i·Δc, ψ_{i±1} = ψ_i·exp(±w·Δc·(d_i ∓ Δc/2)), and each factor is the
  // previous one times exp(−w·Δc²) = exp(−h). |d_c| ≤
  // Δc/2 makes every factor ≤ 1, so nothing overflows for any valid layout; far kernels underflow to 0.
  const int centre = std::min(hi, std::max(lo, static_cast<int>(std::lround(s / spacing))));
  const double d_centre = s - centre * spacing;
  const double psi_centre = std::exp(-0.5 * width * d_centre * d_centre);
  double psi = psi_centre;
  double factor = std::exp(width * spacing * (d_centre - 0.5 * spacing));
  for (int i = centre; i <= hi; ++i) {
    add(i, psi);
    psi *= factor;
    factor *= ratio_step;
  }
  factor = std::exp(-width * spacing * (d_centre + 0.5 * spacing));
  psi = psi_centre * factor;
  for (int i = centre - 1; i >= lo; --i) {
    add(i, psi);
    factor *= ratio_step;
    psi *= factor;
  }
}

PathModel::PathModel(const PathModelData& data) {
  if (const auto problem = checkPathModelStructure(data)) throw std::invalid_argument(*problem);
  id_ = data.id;
  source_.fill('\0');
  std::memcpy(source_.data(), data.source.data(), data.source.size());
  path_length_ = data.path_length;
  modulation_a_ = data.modulation_a;
  position_.set(data.position_kernels, data.weights_position);
  orientation_.set(data.orientation_kernels, data.weights_orientation);
  x0_ = data.x0;
  xg_ = data.xg;
  eq0_ = data.eq0;
  eqg_ = data.eqg;
  qg_ = Eigen::Quaterniond(data.qg[0], data.qg[1], data.qg[2], data.qg[3]).normalized();
}

PathModelData PathModel::data() const {
  PathModelData data;
  data.id = id_;
  data.source = source_.data();
  data.path_length = path_length_;
  data.modulation_a = modulation_a_;
  const auto export_group = [](const KernelGroup& group, PathKernelLayout& layout, std::vector<double>& weights) {
    layout = {group.count, group.h, group.theta};
    weights.assign(3 * static_cast<std::size_t>(group.count), 0.0);
    for (int axis = 0; axis < 3; ++axis) {
      for (int i = 0; i < group.count; ++i) weights[axis * group.count + i] = group.weights[3 * i + axis];
    }
  };
  export_group(position_, data.position_kernels, data.weights_position);
  export_group(orientation_, data.orientation_kernels, data.weights_orientation);
  data.x0 = x0_;
  data.xg = xg_;
  data.eq0 = eq0_;
  data.eqg = eqg_;
  data.qg = Eigen::Vector4d(qg_.w(), qg_.x(), qg_.y(), qg_.z());
  return data;
}

void PathModel::modulated(const KernelGroup& group, double s, Eigen::Vector3d& u,
                          Eigen::Vector3d& du) const noexcept {
  if (group.count == 0) {
    u.setZero();
    du.setZero();
    return;
  }
  Eigen::Vector3d a, da;
  double b, db;
  group.evaluate(s, a, da, b, db);
  const double decay = std::exp(-modulation_a_ * (1.0 - s));
  const double m = s * (1.0 - decay);
  const double dm = (1.0 - decay) - modulation_a_ * s * decay;
  const Eigen::Vector3d ratio = a / b;
  u = m * ratio;
  du = dm * ratio + m * (da * b - a * db) / (b * b);
}

Eigen::Vector3d PathModel::position(double s) const noexcept {
  Eigen::Vector3d p, dp;
  positionAndDerivative(s, p, dp);
  return p;
}

void PathModel::positionAndDerivative(double s, Eigen::Vector3d& position,
                                      Eigen::Vector3d& position_ds) const noexcept {
  if (!clampS(s)) {
    position.setConstant(kNaN);
    position_ds.setConstant(kNaN);
    return;
  }
  Eigen::Vector3d u, du;
  modulated(position_, s, u, du);
  position = (1.0 - s) * x0_ + s * xg_ + u;
  position_ds = xg_ - x0_ + du;
}

Eigen::Quaterniond PathModel::orientation(double s) const noexcept {
  Eigen::Quaterniond q, dq;
  if (!clampS(s)) {
    q.coeffs().setConstant(kNaN);
    return q;
  }
  orientationAndDerivative(s, q, dq);
  return q;
}

void PathModel::orientationAndDerivative(double s, Eigen::Quaterniond& q, Eigen::Quaterniond& dq) const noexcept {
  Eigen::Vector3d u, du;
  modulated(orientation_, s, u, du);
  const Eigen::Vector3d r = 0.5 * ((1.0 - s) * eq0_ + s * eqg_ + u);  // e/2
  const Eigen::Vector3d dr = 0.5 * (eqg_ - eq0_ + du);
  const double theta = r.norm();
  const double sn = sinc(theta);
  const double r_dr = r.dot(dr);
  // E = exp(r) = [cos θ, sinc(θ)·r];  dE/ds = [−sinc(θ)·(r·r'), sinc(θ)·r' + c(θ)·(r·r')·r].
  const Eigen::Vector4d e(std::cos(theta), sn * r.x(), sn * r.y(), sn * r.z());
  const Eigen::Vector3d de_vec = sn * dr + sincDerivativeOverTheta(theta) * r_dr * r;
  const Eigen::Vector4d de(-sn * r_dr, de_vec.x(), de_vec.y(), de_vec.z());
  q = conjugateTimes(e, qg_);
  dq = conjugateTimes(de, qg_);
}

PathSample PathModel::sample(double s) const noexcept {
  PathSample out;
  if (!clampS(s)) {
    out.s = kNaN;
    out.position.setConstant(kNaN);
    out.position_ds.setConstant(kNaN);
    out.orientation.coeffs().setConstant(kNaN);
    out.orientation_ds.setConstant(kNaN);
    out.angular_rate_ds.setConstant(kNaN);
    return out;
  }
  out.s = s;
  positionAndDerivative(s, out.position, out.position_ds);
  Eigen::Quaterniond dq;
  orientationAndDerivative(s, out.orientation, dq);
  out.orientation_ds = Eigen::Vector4d(dq.w(), dq.x(), dq.y(), dq.z());
  out.angular_rate_ds = 2.0 * (dq * out.orientation.conjugate()).vec();
  return out;
}

PathClosestPoint PathModel::closestPoint(const Eigen::Vector3d& point) const noexcept {
  return closestPointIn(point, 0.0, 1.0, kGlobalSamples);
}

PathClosestPoint PathModel::closestPoint(const Eigen::Vector3d& point, double s_hint,
                                         double window) const noexcept {
  if (!std::isfinite(s_hint) || !std::isfinite(window)) return closestPoint(point);
  s_hint = std::min(1.0, std::max(0.0, s_hint));
  window = std::min(1.0, std::max(1e-6, std::abs(window)));
  return closestPointIn(point, std::max(0.0, s_hint - window), std::min(1.0, s_hint + window), kLocalSamples);
}

PathClosestPoint PathModel::closestPointIn(const Eigen::Vector3d& point, double s_lo, double s_hi,
                                           int samples) const noexcept {
  PathClosestPoint best;
  if (!point.allFinite()) {
    best.s = kNaN;
    best.distance = kNaN;
    best.position.setConstant(kNaN);
    return best;
  }
  // Coarse sampling: the best sample and its neighbours bracket a local minimum of the distance.
  const double step = (s_hi - s_lo) / (samples - 1);
  double best_d2 = std::numeric_limits<double>::infinity();
  int best_k = 0;
  for (int k = 0; k < samples; ++k) {
    const double d2 = (position(s_lo + k * step) - point).squaredNorm();
    if (d2 < best_d2) {
      best_d2 = d2;
      best_k = k;
    }
  }
  double lo = s_lo + std::max(0, best_k - 1) * step;
  double hi = s_lo + std::min(samples - 1, best_k + 1) * step;
  double s = s_lo + best_k * step;
  int evaluations = samples;
  // Safeguarded Gauss-Newton on g(s) = F'(s)·(F(s) − p): g > 0 means the minimum lies below s.
  const double tolerance = kClosestTolerance / std::max(path_length_, kPathMinLength);  // in s
  Eigen::Vector3d f, df;
  for (int it = 0; it < kMaxRefineIterations; ++it) {
    positionAndDerivative(s, f, df);
    ++evaluations;
    const double g = df.dot(f - point);
    const double gn = df.squaredNorm();
    if (g > 0.0) {
      hi = s;
    } else {
      lo = s;
    }
    double next = gn > 0.0 ? s - g / gn : 0.5 * (lo + hi);
    // A Newton step below the tolerance means s is the minimum (it may land on the bracket's end,
    // which was just set to s, and must not be replaced by a bisection then).
    if (std::abs(next - s) < tolerance) break;
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    s = next;
    if (hi - lo < tolerance) break;
  }
  best.s = s;
  best.position = position(s);
  best.distance = (best.position - point).norm();
  best.evaluations = evaluations + 1;
  // The refinement never returns a worse point than the best sample (it could only at a kernel
  // truncation step, by micrometres).
  const double s_sample = s_lo + best_k * step;
  if (best.distance * best.distance > best_d2) {
    best.s = s_sample;
    best.position = position(s_sample);
    best.distance = std::sqrt(best_d2);
    ++best.evaluations;
  }
  return best;
}

}  // namespace robdvt
