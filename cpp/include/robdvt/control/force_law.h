// Velocity-based force laws along the probe axis n_z (paper Sec. III-B/C, Eq. 2–5) and the
// baselines they are compared with. Pure, real-time safe. Sign convention: e_f = f − f_d (N);
// a positive velocity moves the desired position along +n_z, i.e. into the tissue (m/s).
#pragma once

#include <array>

namespace robdvt {

// Bounded-barrier-Lyapunov error transform of Eq. 2:
//   ε_f = |e_f| k_n T(z) z,  z = tanh(k_h · clamp(e_f, ±k_c) / k_c),
//   T(z) = (k_h k_s² / k_c) (1 − z²) / (1 − k_s² z²)²,
// with k_n, k_h from k_s through ζ = sqrt((3k_s − sqrt(4 − 3k_s²)) / (2k_s)).
class BoundedBarrierTransform {
 public:
  BoundedBarrierTransform(double k_c, double k_s);  // k_c > 0 (N), k_s in (0, 1)
  double operator()(double e_f) const;               // ε_f, N; odd, and = e_f for |e_f| ≥ k_c
  double kC() const { return k_c_; }
  double kN() const { return k_n_; }
  double kH() const { return k_h_; }
  double zeta() const { return zeta_; }
  double shape(double z) const;  // T(z)

 private:
  double k_c_;
  double k_s_;
  double zeta_;
  double k_h_;
  double k_n_;
};

// The "constrained" baseline's error transform: the gradient of the log-type barrier Lyapunov
// function V(e) = (k_c²/2)·ln(k_c² / (k_c² − e²)) (Tee, Ge & Tay, Automatica 45(4), 2009, the
// BLF of Halt et al. 2019 as Huang et al. describe it), ∂V/∂e = e·k_c² / (k_c² − e²): slope 1 at
// e = 0, infinite at |e| = k_c. e is clipped to ±clip (< k_c) first, as Huang et al. did "to
// ensure safety and the feasibility condition". N.
double logBarrierTransform(double e_f, double k_c, double clip);

enum class ForceControllerType {
  kProposed,              // Eq. 2–5
  kConstrained,           // log-BLF law of Halt et al. 2019: v' = −k_b ∂V/∂e
  kImpedance,             // plain Cartesian impedance, no force measurement in the law
  kFundamental,           // v' = −k e_f
  kImpedanceFeedForward,  // the impedance with f_d fed forward, faded in with α (named variant)
};

// Every force controller, in the order they are listed to users.
inline constexpr std::array<ForceControllerType, 5> kForceControllerTypes{
    ForceControllerType::kProposed, ForceControllerType::kConstrained,
    ForceControllerType::kImpedance, ForceControllerType::kFundamental,
    ForceControllerType::kImpedanceFeedForward};

const char* forceControllerName(ForceControllerType type);
// True for the impedance baselines (no velocity force loop: their reference moves at v_0).
bool isImpedanceController(ForceControllerType type);

struct ForceLawParams {
  double k_c = 0.4;       // N, error constraint (proposed and constrained)
  double k_s = 0.99;      // derivative shaping of Eq. 2
  double k_mf = 0.008;    // m/s per N, gain on the transformed error
  double k_f = 0.0065;    // m/s per N, gain on the raw error
  double constrained_clip = 0.38;    // N, error clip of the constrained baseline
  double constrained_gain = 0.00385; // m/s per N, k_b of the constrained baseline (see config)
  double fundamental_gain = 0.005;   // m/s per N, k of the fundamental baseline
};

// v_f' for a velocity-type controller (the impedance baselines have no force loop and return 0:
// ContactController moves their reference instead): Eq. 3 for kProposed,
// −k_b·logBarrierTransform(e_f) for kConstrained, −k e_f for kFundamental. m/s along n_z.
class ForceLaw {
 public:
  ForceLaw(ForceControllerType type, const ForceLawParams& params);
  double velocity(double e_f) const;
  ForceControllerType type() const { return type_; }

 private:
  ForceControllerType type_;
  ForceLawParams params_;
  BoundedBarrierTransform transform_;
};

// Contact-establishment filter of Eq. 4: α̇ + f_high k_α α = k_α Clamp(f, f_low, f_high),
// Clamp = 0 below f_low, f inside, f_high above; α ∈ [0, 1] rises to 1 once f ≥ f_high with time
// constant 1/(k_α f_high). Integrated exactly over each period (stable for any period).
struct ContactFilterParams {
  double f_low = 1.0;    // N
  double f_high = 2.0;   // N
  double k_alpha = 10.0; // 1/(N·s)
};

class ContactEstablishmentFilter {
 public:
  explicit ContactEstablishmentFilter(const ContactFilterParams& params) : params_(params) {}
  double update(double f, double dt);  // returns the new α
  double alpha() const { return alpha_; }
  void reset(double alpha = 0.0) { alpha_ = alpha; }
  static double clampForce(double f, double f_low, double f_high);

 private:
  ContactFilterParams params_;
  double alpha_ = 0.0;
};

// Eq. 5: v_f = α v_f' + (1 − α) v_0.
inline double blendedForceVelocity(double alpha, double v_prime, double v_approach) {
  return alpha * v_prime + (1.0 - alpha) * v_approach;
}

// How a velocity-type force law lands (config contact.landing_law).
//   kPaper       Eq. 4–5 alone: the reference depth z_f moves at v_f.
//   kSpringLead  Eq. 4–5 and, while landing until the force first reaches f_d, the spring-lead
//                correction (springLeadDepth). On the
//                non-ideal plant with the paper's law alone, the arm's momentum and the damping,
//                not the Cartesian spring, carry the force up to 5.2 of 6 N; when the probe
//                stops the spring is ~1.5 N short of the force, and the unmodelled joint
//                friction holds the arm until v_f (12 mm/s there) has wound it up: a 0.1 s
//                stall, and another at e_f ≈ −0.2 N where v_f is 2 mm/s.
enum class LandingLaw { kPaper, kSpringLead };

inline constexpr std::array<LandingLaw, 2> kLandingLaws{LandingLaw::kPaper, LandingLaw::kSpringLead};

const char* landingLawName(LandingLaw law);

// The spring-lead correction of the reference depth z_f (m along n_z, deeper = larger). The
// Cartesian spring of stiffness k_z (N/m) along n_z alone holds the measured force f (N) with
// the reference f / k_z deeper than the probe (depth probe_depth, m, same axis and origin).
// While the probe is in contact and short of the target (f_low ≤ f < f_d, N) and moves in
// slower than the law asks (probe_speed < v_f, m/s along n_z), returns
// max(z_f, probe_depth + f / k_z): a stalled probe gets at once the spring that holds the force
// it already presses with, instead of waiting for v_f to wind it up. Otherwise returns z_f: a
// probe moving in faster than v_f (coasting on its momentum) is braked by the law as in the
// paper, and once f ≥ f_d the paper's law acts alone. It never moves the reference out and never
// asks the spring for more than the measured force. Pure, real-time safe.
double springLeadDepth(double z_f, double probe_depth, double probe_speed, double v_f, double f,
                       double f_d, double f_low, double k_z);

// How a velocity-type force law follows a changing f_d (config contact.tracking_law).
//   kPaper        Eq. 3–5 alone: v_f' acts on e_f only. While f_d ramps at ḟ_d the reference must
//                 move at ḟ_d (1/k_e + 1/k_z) along n_z (k_e the tissue, k_z the Cartesian
//                 spring in series), and the law lags by the e_f at which v_f'(e_f) asks that
//                 speed: 0.52 N for the proposed law at 5 N/s on 1500 N/m tissue under a
//                 1200 N/m spring (beyond ±k_c, v_f' = −(k_mf + k_f) e_f).
//   kFeedForward  Eq. 5 with what the controller knows of ḟ_d fed forward:
//                   v_f = α (v_f'(e_f) + v_ff) + (1 − α) v_0,  v_ff = forceRateFeedForward(ḟ_d, k̂_e, k_z),
//                 k̂_e from TissueStiffnessEstimator; in INTERACT besides, the hand's own push
//                 along n_z (f_i·n_z, which the F/T does not see) is held off the tissue by the
//                 arm (ContactController::setHandForce): the hand changes f_d through Eq. 8, not
//                 the contact force directly. Eq. 3's feedback is left as it is.
enum class TrackingLaw { kPaper, kFeedForward };

inline constexpr std::array<TrackingLaw, 2> kTrackingLaws{TrackingLaw::kPaper, TrackingLaw::kFeedForward};

const char* trackingLawName(TrackingLaw law);

// The reference speed along n_z (m/s, into the tissue positive) that changes the contact force
// at f_d_rate (N/s) against tissue of tangent stiffness k_tissue (N/m) pressed through a spring
// of stiffness k_spring (N/m) in series: f_d_rate (1/k_tissue + 1/k_spring). Both > 0.
double forceRateFeedForward(double f_d_rate, double k_tissue, double k_spring);

// Online estimate of the tissue's tangent stiffness k_e = ∂f/∂δ (N/m) along the probe axis, from
// the measured contact force f (N) and the probe's depth δ along n_z (m, any origin fixed over a
// contact): a least-squares fit of the increments (Δf, Δδ) between samples sample_period apart,
//   k̂_e = (Σ w Δf Δδ + w_0 k_prior) / (Σ w Δδ² + w_0),   w_0 = prior_depth²,
// with each older increment's weight w multiplied by exp(−|Δδ| / memory_depth) at every new one:
// the fit forgets over depth travelled, not over time (stiffening tissue's k_e is a function of
// the indentation; a probe held still keeps its estimate). Only samples in contact (f ≥ f_low)
// count; k̂_e is limited to [k_min, k_max]. White force noise is uncorrelated with Δδ and
// averages out; the tissue's damping (∝ δ̈ over a ramp) and relaxation enter as the apparent
// stiffness of the recent motion, which is what a feed-forward of ḟ_d needs. Real-time safe.
struct StiffnessEstimatorParams {
  double prior = 1500.0;           // N/m, k̂_e before any motion in contact
  double prior_depth = 0.00005;    // m: the prior weighs as one increment of this depth
  double memory_depth = 0.002;     // m of depth over which old increments are forgotten (1/e)
  double sample_period = 0.01;     // s between the increments' samples
  double k_min = 200.0;            // N/m
  double k_max = 20000.0;          // N/m
  double f_low = 1.0;              // N: contact (the contact filter's f_low)
};

class TissueStiffnessEstimator {
 public:
  explicit TissueStiffnessEstimator(const StiffnessEstimatorParams& params) : params_(params) {
    reset();
  }
  // Forgets every increment (k̂_e back to the prior).
  void reset();
  // One tick: force f (N), probe depth (m), dt (s). Returns k̂_e (N/m).
  double update(double f, double depth, double dt);
  double stiffness() const { return stiffness_; }

 private:
  StiffnessEstimatorParams params_;
  double sum_fz_ = 0.0;    // Σ w Δf Δδ, N·m
  double sum_zz_ = 0.0;    // Σ w Δδ², m²
  double since_ = 0.0;     // s since the last sample
  bool have_sample_ = false;
  double last_f_ = 0.0;    // N
  double last_depth_ = 0.0;  // m
  double stiffness_ = 0.0;    // N/m, k̂_e
};

}  // namespace robdvt
