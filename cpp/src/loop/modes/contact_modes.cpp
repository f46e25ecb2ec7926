#include "robdvt/loop/modes/contact_modes.h"

#include <algorithm>
#include <cmath>

namespace robdvt {

void LandMode::enter(const PathPlan& plan, double s_start, double f_d, const ModeInputs& in,
                     ControllerStatus& status) {
  approach_.start(plan, s_start, f_d, in);
  status.phase = approach_.phase();
  status.s = approach_.s();
  status.f_d = f_d;
  status.motion_done = false;
}

Vector7d LandMode::run(const ModeInputs& in, ControllerStatus& status, ModeRequest& request) {
  const Vector7d torque = approach_.run(*in.context.plan, in, status, request);
  status.phase = approach_.phase();
  status.motion_done = approach_.settled();
  return torque;
}

bool LandMode::inContactPhase() const { return approach_.inContactPhase(); }

void SweepMode::enter(const PathPlan& plan, double s_start, double s_end, double v_s, double f_d,
                      const ModeInputs& in, ControllerStatus& status) {
  s_start_ = s_start;
  s_end_ = s_end;
  speed_ = std::min(v_s, config_.safety.max_scan_speed);
  probe_speed_ = 0.0;
  done_ = false;
  reached_start_ = false;
  const std::optional<double> taken_over = approach_.takeOverOrStart(plan, s_start_, f_d, in);
  s_ = taken_over.value_or(s_start_);
  status.phase = taken_over ? ModePhase::kSweeping : approach_.phase();
  status.s = s_;
  status.f_d = f_d;
  status.motion_done = false;
}

Vector7d SweepMode::run(const ModeInputs& in, ControllerStatus& status, ModeRequest& request) {
  const PathPlan& plan = *in.context.plan;
  if (approach_.handingOver()) {
    const ContactApproach::HandOverTick tick = approach_.runHandOver(plan, in, status, request);
    if (tick.ready_at) s_ = *tick.ready_at;
    return tick.torque;
  }
  // s moves to s_start first (if the probe was taken over elsewhere), then to s_end, at v_s or
  // slower where the plan's speed profile says so, speeding up and slowing down to a stop at the
  // goal at scan_acceleration.
  const double goal = reached_start_ ? s_end_ : s_start_;
  const double path_length = plan.path.pathLength();
  const double remaining = std::abs(goal - s_) * path_length;  // m
  const double acceleration = config_.reachability.scan_acceleration;
  const double target = std::min({speed_, plan.speedLimitAt(s_),
                                  std::sqrt(2.0 * acceleration * remaining)});
  const double dv = acceleration * in.context.dt;
  probe_speed_ = std::clamp(target, probe_speed_ - dv, probe_speed_ + dv);
  const double step = std::max(probe_speed_, dv) * in.context.dt;  // never stalls short of it
  double s_rate = 0.0;
  if (!done_) {
    if (remaining <= step) {
      s_ = goal;
      probe_speed_ = 0.0;
      if (reached_start_) {
        done_ = true;
      } else {
        reached_start_ = true;
      }
    } else {
      s_rate = std::copysign(probe_speed_ / path_length, goal - s_);
      s_ += s_rate * in.context.dt;
    }
  }
  const Vector7d torque = contact_.torque(plan, s_, s_rate, in, status);
  status.phase = ModePhase::kSweeping;
  status.motion_done = done_;
  return torque;
}

bool SweepMode::inContactPhase() const { return approach_.inContactPhase(); }

}  // namespace robdvt
