#include "robdvt/control/safety_filter.h"

namespace robdvt {

SafetyFilter::SafetyFilter(const SafetyLimits& limits) : limits_(limits) {}

void SafetyFilter::reset(const Vector7d& last_command) { last_command_ = last_command; }

unsigned SafetyFilter::apply(const Vector7d& command, Vector7d& safe_command) {
  unsigned flags = kNone;
  Vector7d target = command;
  if (!command.allFinite()) {
    flags |= kNonFinite;
    target = last_command_;
  }
  const Vector7d saturated = target.cwiseMax(-limits_.tau_max).cwiseMin(limits_.tau_max);
  if (saturated != target) flags |= kSaturated;
  const double max_step = limits_.tau_rate_max * limits_.period;
  const Vector7d step = saturated - last_command_;
  if (step.cwiseAbs().maxCoeff() > max_step) {
    flags |= kRateLimited;
    safe_command = last_command_ + step.cwiseMax(-max_step).cwiseMin(max_step);
  } else {
    safe_command = saturated;
  }
  last_command_ = safe_command;
  return flags;
}

}  // namespace robdvt
