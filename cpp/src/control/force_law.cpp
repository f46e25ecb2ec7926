#include "robdvt/control/force_law.h"

#include <algorithm>
#include <cmath>

namespace robdvt {

BoundedBarrierTransform::BoundedBarrierTransform(double k_c, double k_s) : k_c_(k_c), k_s_(k_s) {
  zeta_ = std::sqrt((3.0 * k_s - std::sqrt(4.0 - 3.0 * k_s * k_s)) / (2.0 * k_s));
  k_h_ = std::log(std::sqrt((1.0 + zeta_) / (1.0 - zeta_)));
  k_n_ = 1.0 / (shape(zeta_) * zeta_);
}

double BoundedBarrierTransform::shape(double z) const {
  const double denominator = 1.0 - k_s_ * k_s_ * z * z;
  return (k_h_ * k_s_ * k_s_ / k_c_) * (1.0 - z * z) / (denominator * denominator);
}

double BoundedBarrierTransform::operator()(double e_f) const {
  const double z = std::tanh(k_h_ * std::clamp(e_f, -k_c_, k_c_) / k_c_);
  return std::abs(e_f) * k_n_ * shape(z) * z;
}

double logBarrierTransform(double e_f, double k_c, double clip) {
  const double e = std::clamp(e_f, -clip, clip);
  return e * k_c * k_c / (k_c * k_c - e * e);
}

const char* forceControllerName(ForceControllerType type) {
  switch (type) {
    case ForceControllerType::kProposed: return "proposed";
    case ForceControllerType::kConstrained: return "constrained";
    case ForceControllerType::kImpedance: return "impedance";
    case ForceControllerType::kFundamental: return "fundamental";
    case ForceControllerType::kImpedanceFeedForward: return "impedance_ff";
  }
  return "unknown";
}

bool isImpedanceController(ForceControllerType type) {
  return type == ForceControllerType::kImpedance || type == ForceControllerType::kImpedanceFeedForward;
}

ForceLaw::ForceLaw(ForceControllerType type, const ForceLawParams& params)
    : type_(type), params_(params), transform_(params.k_c, params.k_s) {}

double ForceLaw::velocity(double e_f) const {
  switch (type_) {
    case ForceControllerType::kProposed:
      return -params_.k_mf * transform_(e_f) - params_.k_f * e_f;
    case ForceControllerType::kConstrained:
      return -params_.constrained_gain * logBarrierTransform(e_f, params_.k_c, params_.constrained_clip);
    case ForceControllerType::kFundamental:
      return -params_.fundamental_gain * e_f;
    case ForceControllerType::kImpedance:
    case ForceControllerType::kImpedanceFeedForward:
      return 0.0;
  }
  return 0.0;
}

const char* landingLawName(LandingLaw law) {
  switch (law) {
    case LandingLaw::kPaper: return "paper";
    case LandingLaw::kSpringLead: return "spring_lead";
  }
  return "unknown";
}

double springLeadDepth(double z_f, double probe_depth, double probe_speed, double v_f, double f,
                       double f_d, double f_low, double k_z) {
  if (f < f_low || f >= f_d || probe_speed >= v_f) return z_f;
  return std::max(z_f, probe_depth + f / k_z);
}

const char* trackingLawName(TrackingLaw law) {
  switch (law) {
    case TrackingLaw::kPaper: return "paper";
    case TrackingLaw::kFeedForward: return "feed_forward";
  }
  return "unknown";
}

double forceRateFeedForward(double f_d_rate, double k_tissue, double k_spring) {
  return f_d_rate * (1.0 / k_tissue + 1.0 / k_spring);
}

void TissueStiffnessEstimator::reset() {
  sum_fz_ = sum_zz_ = since_ = 0.0;
  have_sample_ = false;
  stiffness_ = params_.prior;
}

double TissueStiffnessEstimator::update(double f, double depth, double dt) {
  if (f < params_.f_low) {
    have_sample_ = false;  // an increment spans contact only
    return stiffness_;
  }
  since_ += dt;
  if (have_sample_ && since_ + 0.5 * dt < params_.sample_period) return stiffness_;
  if (have_sample_) {
    const double df = f - last_f_;
    const double dz = depth - last_depth_;
    const double keep = std::exp(-std::abs(dz) / params_.memory_depth);
    sum_fz_ = keep * sum_fz_ + df * dz;
    sum_zz_ = keep * sum_zz_ + dz * dz;
    const double w0 = params_.prior_depth * params_.prior_depth;
    stiffness_ = std::clamp((sum_fz_ + w0 * params_.prior) / (sum_zz_ + w0), params_.k_min,
                            params_.k_max);
  }
  have_sample_ = true;
  since_ = 0.0;
  last_f_ = f;
  last_depth_ = depth;
  return stiffness_;
}

double ContactEstablishmentFilter::clampForce(double f, double f_low, double f_high) {
  if (f < f_low) return 0.0;
  return std::min(f, f_high);
}

double ContactEstablishmentFilter::update(double f, double dt) {
  const double rate = params_.k_alpha * params_.f_high;  // 1/s
  const double target = clampForce(f, params_.f_low, params_.f_high) / params_.f_high;
  alpha_ = target + (alpha_ - target) * std::exp(-rate * dt);
  return alpha_;
}

}  // namespace robdvt
