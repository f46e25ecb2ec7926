// The 6D scan path of the paper's Sec. IV-A (Alg. 1, Eq. 3-9): position F_p(s) and orientation
// F_Q(s) of the probe frame P in the base frame B over the normalised arc length s in [0, 1]
// (s·s_N is the distance along the path, s_N = path_length in m). Python fits the model
// (python/robdvt/path/fit.py); this class is the one evaluator, bound to Python as
// robdvt._core.PathModel.
//
// Kernels (one group for position, one for orientation): n truncated Gaussians on s in [0, 1] with
// centres c_i = i·Δc, Δc = 1/(n − 1), width w = h/Δc², truncated at θ standard deviations:
//     ψ_i(s) = exp(−½·w·(s − c_i)²)  if |s − c_i| ≤ θ/√w,  else 0.
// With the paper's h = 3, θ = 3.5 every s sees at most 5 kernels of a group, with the fitter's
// h = 1, θ = 5 at most 11 (python/robdvt/path/fit.py says why). Per axis j,
//     u_j(s) = M(s)·Σ_i ψ_i(s)·w_ij / Σ_i ψ_i(s),   M(s) = s·(1 − exp(−a·(1 − s))).
// Position (Eq. 6):     F_p(s) = (1 − s)·x0 + s·xg + u_p(s)                              [m, B]
// Orientation (Eq. 8):  e(s)   = (1 − s)·e_Q0 + s·e_Qg + u_Q(s),   e = 2·log(Q_g ⊗ conj(Q)),
//                       F_Q(s) = conj(exp(e(s)/2)) ⊗ Q_g          (unit, P → B, w x y z)
// with log/exp the quaternion maps of the paper (|e| is the angle of the rotation from F_Q(s) to
// Q_g). M vanishes at both ends, so F_p(0) = x0, F_p(1) = xg, F_Q(0) = conj(exp(e_Q0/2)) ⊗ Q_g and
// F_Q(1) = Q_g (e_Qg = 0 for fitted models) hold exactly.
// The truncation makes ψ_i step by exp(−θ²/2) of its peak (2.2e-3 for θ = 3.5) at |s − c_i| = θ/√w:
// F_p steps there by up to ~10 µm (7 µm on the 0.3 m S-curve of tests/data/golden_path_model.json)
// and the analytic s-derivatives below are those of the smooth pieces.
//
// s outside [0, 1] is clamped to it; a non-finite s gives non-finite outputs (so that the safety
// filter, not a silent jump to an end of the path, deals with an upstream bug).
//
// Real-time safety: a PathModel owns fixed-size storage (at most kPathMaxKernels kernels per group,
// ≈12 KB, no heap), so copying or assigning one never allocates. Construction validates and may throw
// (not real-time). Every evaluation and closest-point query is noexcept, allocation-free and
// bounded in time.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "robdvt/core/types.h"

namespace robdvt {

inline constexpr int kPathMaxKernels = 256;     // per group (position, orientation)
inline constexpr int kPathMaxSourceLength = 31;  // characters of the source tag

// Layout of one kernel group.
struct PathKernelLayout {
  int count = 0;       // number of kernels n, 2 ≤ n ≤ kPathMaxKernels
  double h = 0.0;      // width factor: w = h/Δc²
  double theta = 0.0;  // truncation, in standard deviations of the Gaussian
};

// Plain-array form of a model, as carried by path_model_t (LCM) and the JSON file.
struct PathModelData {
  std::int64_t id = 0;          // publisher's model id
  std::string source;           // tag: "coarse", "optimized", ...
  double path_length = 0.0;     // s_N, m
  double modulation_a = 0.0;    // a of M(s), dimensionless, > 0
  PathKernelLayout position_kernels;
  PathKernelLayout orientation_kernels;
  std::vector<double> weights_position;     // 3·n_p, axis-major: all x weights, then y, then z (m)
  std::vector<double> weights_orientation;  // 3·n_Q, axis-major (rad)
  Eigen::Vector3d x0 = Eigen::Vector3d::Zero();   // start position, m, B
  Eigen::Vector3d xg = Eigen::Vector3d::Zero();   // goal position, m, B
  Eigen::Vector3d eq0 = Eigen::Vector3d::Zero();  // e_Q at s = 0, rad
  Eigen::Vector3d eqg = Eigen::Vector3d::Zero();  // e_Q at s = 1, rad
  Eigen::Vector4d qg = Eigen::Vector4d(1.0, 0.0, 0.0, 0.0);  // goal orientation Q_g, w x y z
};

// One evaluation of the model: the pose and its derivatives with respect to s.
struct PathSample {
  double s = 0.0;                                        // the s evaluated (after clamping)
  Eigen::Vector3d position = Eigen::Vector3d::Zero();    // F_p(s), m, B
  Eigen::Vector3d position_ds = Eigen::Vector3d::Zero(); // dF_p/ds, m per unit s (|·| ≈ s_N)
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();  // F_Q(s), P → B
  Eigen::Vector4d orientation_ds = Eigen::Vector4d::Zero();         // dF_Q/ds, w x y z
  // ω_s = 2·vec(dF_Q/ds ⊗ conj(F_Q)): angular velocity in B per unit s, rad. The reference
  // twist while moving along the path at ds/dt is (position_ds, angular_rate_ds)·ds/dt.
  Eigen::Vector3d angular_rate_ds = Eigen::Vector3d::Zero();
};

// Result of a closest-point query.
struct PathClosestPoint {
  double s = 0.0;                                      // parameter of the closest path point found
  double distance = 0.0;                               // |F_p(s) − p|, m
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // F_p(s), m, B
  int evaluations = 0;                                 // model evaluations spent (bounded)
};

class PathModel {
 public:
  static constexpr int kLocalSamples = 17;          // coarse samples of a query around a hint
  static constexpr int kGlobalSamples = 129;        // coarse samples of a query over [0, 1]
  static constexpr int kMaxRefineIterations = 16;   // safeguarded Newton steps after sampling

  // An empty model: zero kernels, the constant pose (origin, identity). empty() tells it apart.
  PathModel() = default;

  // Throws std::invalid_argument with the reason (checkPathModelStructure) if `data` is malformed.
  // Not real-time (validation only; no workspace check here, see validatePathModel).
  explicit PathModel(const PathModelData& data);

  bool empty() const { return position_.count == 0; }
  std::int64_t id() const { return id_; }
  const char* source() const { return source_.data(); }
  double pathLength() const { return path_length_; }  // s_N, m
  double modulationA() const { return modulation_a_; }
  int positionKernelCount() const { return position_.count; }
  int orientationKernelCount() const { return orientation_.count; }

  // Back to plain arrays (allocates; not real-time). PathModel(data()) reproduces this model.
  PathModelData data() const;

  // Evaluations, all real-time safe.
  Eigen::Vector3d position(double s) const noexcept;
  Eigen::Quaterniond orientation(double s) const noexcept;
  void positionAndDerivative(double s, Eigen::Vector3d& position, Eigen::Vector3d& position_ds) const noexcept;
  PathSample sample(double s) const noexcept;  // full 6D pose and derivatives

  // Closest path point to `point` (m, B). The global query samples [0, 1] at kGlobalSamples points;
  // the local one samples [s_hint − window, s_hint + window] ∩ [0, 1] at kLocalSamples points (the
  // 1 kHz form: the hint is the previous tick's s). Both then refine the best sample with at most
  // kMaxRefineIterations safeguarded Gauss-Newton steps on d/ds |F_p(s) − point|² = 0 inside the
  // bracket of its two neighbours, so they find the global (resp. window) minimum whenever the
  // sampling resolves it. Real-time safe, at most kGlobalSamples + kMaxRefineIterations evaluations.
  PathClosestPoint closestPoint(const Eigen::Vector3d& point) const noexcept;
  PathClosestPoint closestPoint(const Eigen::Vector3d& point, double s_hint, double window) const noexcept;

 private:
  struct KernelGroup {
    int count = 0;
    double h = 0.0;
    double theta = 0.0;
    double spacing = 0.0;  // Δc
    double width = 0.0;    // w = h/Δc²
    double radius = 0.0;   // θ/√w
    double ratio_step = 0.0;  // exp(−w·Δc²) = exp(−h), the ψ recurrence's step (evaluate)
    std::array<double, 3 * kPathMaxKernels> weights{};  // interleaved: [3·i + axis]

    void set(const PathKernelLayout& layout, const std::vector<double>& axis_major_weights);
    // a = Σψ_i·w_i (per axis), b = Σψ_i and their s-derivatives at s ∈ [0, 1].
    void evaluate(double s, Eigen::Vector3d& a, Eigen::Vector3d& da, double& b, double& db) const noexcept;
  };

  // u(s) = M(s)·a/b and du/ds for one group.
  void modulated(const KernelGroup& group, double s, Eigen::Vector3d& u, Eigen::Vector3d& du) const noexcept;
  // F_Q(s) and dF_Q/ds at a clamped, finite s.
  void orientationAndDerivative(double s, Eigen::Quaterniond& q, Eigen::Quaterniond& dq) const noexcept;
  PathClosestPoint closestPointIn(const Eigen::Vector3d& point, double s_lo, double s_hi,
                                  int samples) const noexcept;

  std::int64_t id_ = 0;
  std::array<char, kPathMaxSourceLength + 1> source_{};
  double path_length_ = 0.0;
  double modulation_a_ = 1.0;
  KernelGroup position_;
  KernelGroup orientation_;
  Eigen::Vector3d x0_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d xg_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d eq0_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d eqg_ = Eigen::Vector3d::Zero();
  Eigen::Quaterniond qg_ = Eigen::Quaterniond::Identity();
};

}  // namespace robdvt
