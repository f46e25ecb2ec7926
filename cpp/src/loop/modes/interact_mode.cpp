#include "robdvt/loop/modes/interact_mode.h"

#include <algorithm>

namespace robdvt {
namespace {

// The hand's force f_i (B) from this tick's estimate and F/T reading.
Eigen::Vector3d handForce(const ModeInputs& in) {
  return interactionForce(in.state.O_F_ext_hat_K, in.contact.force_P,
                          in.kinematics.pose.orientation.toRotationMatrix());
}

}  // namespace

void InteractMode::enter(const PathPlan& plan, double s_start, double f_d, bool detent,
                         bool continuing, const ModeInputs& in, ControllerStatus& status) {
  const VirtualFixtureParams& limits = config_.interact.fixture;
  f_d_start_ = std::clamp(f_d, limits.f_min, limits.f_max);
  fixture_.setDetent(detent, s_start);
  if (continuing && !approach_.handingOver() && contact_.engaged()) {
    // The fixture goes on as it is (s, its speed, the hand's filter, the stiffness): only f_d's
    // target and the detent are new.
    fixture_.setDesiredForce(f_d_start_);
    status.phase = in.context.pedal_pressed ? ModePhase::kPressing : ModePhase::kGuiding;
    status.s = fixture_.s();
    status.motion_done = true;
    return;
  }
  const std::optional<double> taken_over = approach_.takeOverOrStart(plan, s_start, f_d_start_, in);
  if (taken_over) startFixture(*taken_over, in);
  status.phase = taken_over ? ModePhase::kGuiding : approach_.phase();
  status.s = taken_over ? fixture_.s() : s_start;
  status.f_d = f_d_start_;
  status.motion_done = false;
}

void InteractMode::startFixture(double s, const ModeInputs& in) {
  fixture_.reset(s, f_d_start_, handForce(in));
  fixture_started_ = in.context.t;
}

CartesianImpedanceGains InteractMode::gains(double t) const {
  const double ramp = config_.interact.stiffness_ramp;
  const double w = ramp > 0.0 ? std::clamp((t - fixture_started_) / ramp, 0.0, 1.0) : 1.0;
  const CartesianImpedanceGains& from = config_.contact;
  const CartesianImpedanceGains& to = config_.interact.gains;
  CartesianImpedanceGains blended = from;
  blended.stiffness = (1.0 - w) * from.stiffness + w * to.stiffness;
  blended.damping = (1.0 - w) * from.damping + w * to.damping;
  return blended;
}

Vector7d InteractMode::run(const ModeInputs& in, ControllerStatus& status, ModeRequest& request) {
  const PathPlan& plan = *in.context.plan;
  if (approach_.handingOver()) {
    const ContactApproach::HandOverTick tick = approach_.runHandOver(plan, in, status, request);
    if (tick.ready_at) startFixture(*tick.ready_at, in);
    return tick.torque;
  }
  const PathSample sample = plan.sample(fixture_.s());
  const Eigen::Vector3d tangent = sample.position_ds.normalized();
  const Eigen::Vector3d axis = in.kinematics.pose.orientation * Eigen::Vector3d::UnitZ();
  fixture_.update(handForce(in), tangent, axis, in.context.pedal_pressed, plan.path.pathLength(),
                  plan.speedLimitAt(fixture_.s()), in.context.dt);
  contact_.setTargetForce(fixture_.desiredForce());
  const double c_z = config_.interact.fixture.force_force_limit;
  contact_.setHandForce(std::clamp(axis.dot(handForce(in)), -c_z, c_z));
  const Vector7d torque =
      contact_.torque(plan, fixture_.s(), fixture_.sRate(), in, status, gains(in.context.t));
  status.phase = in.context.pedal_pressed ? ModePhase::kPressing : ModePhase::kGuiding;
  status.interaction_force = in.kinematics.pose.orientation.conjugate() * fixture_.filteredForce();
  status.motion_done = true;
  return torque;
}

bool InteractMode::inContactPhase() const { return approach_.inContactPhase(); }

}  // namespace robdvt
