#include "robdvt/loop/modes/contact_approach.h"

#include <cmath>

#include "robdvt/loop/faults.h"

namespace robdvt {
namespace {

// Where the probe is relative to the path point at s, shifted by the contact controller's path
// offset (the line along its probe axis n).
struct ProbeFromPath {
  double height = 0.0;   // m above the skin along −n (negative: pressed in)
  double lateral = 0.0;  // m across n
  double angle = 0.0;    // rad from the path orientation
};

ProbeFromPath offsetFrom(const PathPlan& plan, double s, const Pose& probe,
                         const ContactController& contact) {
  const PathSample sample = plan.sample(s);
  const Eigen::Vector3d n = sample.orientation * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d offset = probe.position - contact.shiftedPathPoint(sample);
  ProbeFromPath result;
  result.height = -n.dot(offset);
  result.lateral = (offset + n * result.height).norm();
  result.angle = orientationErrorAngle(probe.orientation, sample.orientation);
  return result;
}

}  // namespace

void ContactApproach::start(const PathPlan& plan, double s, double f_d, const ModeInputs& in) {
  s_ = s;
  f_d_ = f_d;
  settled_ = false;
  settled_since_ = -1.0;
  const ApproachParams& a = config_.approach;
  if (contact_.engaged() && std::abs(contact_.s() - s) * plan.path.pathLength() <= a.engage_lateral) {
    s_ = contact_.s();  // a LAND re-issued in contact: carry on where the law is
    contact_.setTargetForce(f_d);
    contact_.setLanding(true);
    phase_ = in.contact.touching ? ModePhase::kInContact : ModePhase::kLanding;
    return;
  }
  contact_.disengage();
  const ProbeFromPath here = offsetFrom(plan, s, in.kinematics.pose, contact_);
  if (here.lateral <= a.engage_lateral && here.angle <= a.engage_orientation &&
      here.height <= a.hover_height + a.engage_lateral &&
      here.height >= -config_.safety.land_max_travel) {
    engage(plan, in);
    return;
  }
  // Near the skin anywhere along the path (or pressing anywhere): leave it first, to
  // kLiftClearance above the hover height so that the transit starts clear of the skin.
  constexpr double kNearPathLateral = 0.05;  // m: the skin height is known within this of the path
  constexpr double kLiftClearance = 0.002;   // m
  const PathClosestPoint nearest = plan.path.closestPoint(in.kinematics.pose.position);
  const ProbeFromPath near_path = offsetFrom(plan, nearest.s, in.kinematics.pose, contact_);
  const bool near_skin = near_path.lateral < kNearPathLateral && near_path.height < a.hover_height;
  if (in.contact.touching || near_skin) {
    const double lift = near_skin ? a.hover_height + kLiftClearance - near_path.height
                                  : a.hover_height + kLiftClearance;
    motion_.startLift(in, lift, config_.safety.max_scan_speed);
    phase_ = ModePhase::kLiftOff;
    return;
  }
  const PathSample sample = plan.sample(s);
  const Pose hover{contact_.shiftedPathPoint(sample) -
                       a.hover_height * (sample.orientation * Eigen::Vector3d::UnitZ()),
                   sample.orientation};
  motion_.startTransit(in, hover, 0.0, plan.postureAt(s));
  phase_ = ModePhase::kTransit;
}

std::optional<double> ContactApproach::takeOver(const PathPlan& plan, double f_d,
                                                const ModeInputs& in) {
  if (contact_.engaged()) {
    contact_.setTargetForce(f_d);
    return contact_.s();
  }
  if (!in.contact.touching) return std::nullopt;
  // Pressing near the path (e.g. HOLD after a sweep): take over at the closest path point.
  const ApproachParams& a = config_.approach;
  const PathClosestPoint nearest = plan.path.closestPoint(in.kinematics.pose.position);
  const ProbeFromPath here = offsetFrom(plan, nearest.s, in.kinematics.pose, contact_);
  if (here.lateral > a.engage_lateral || here.angle > a.engage_orientation) return std::nullopt;
  contact_.engage(plan, nearest.s, f_d, in);
  return nearest.s;
}

std::optional<double> ContactApproach::takeOverOrStart(const PathPlan& plan, double s_start,
                                                       double f_d, const ModeInputs& in) {
  const std::optional<double> taken_over = takeOver(plan, f_d, in);
  handing_over_ = !taken_over;
  if (taken_over) {
    phase_ = ModePhase::kInContact;
  } else {
    start(plan, s_start, f_d, in);
  }
  return taken_over;
}

ContactApproach::HandOverTick ContactApproach::runHandOver(const PathPlan& plan,
                                                           const ModeInputs& in,
                                                           ControllerStatus& status,
                                                           ModeRequest& request) {
  HandOverTick tick;
  tick.torque = run(plan, in, status, request);
  status.phase = phase_;
  status.motion_done = false;
  if (settled_) {
    handing_over_ = false;
    tick.ready_at = s_;
  }
  return tick;
}

bool ContactApproach::inContactPhase() const {
  return phase_ == ModePhase::kLiftOff || phase_ == ModePhase::kLanding ||
         phase_ == ModePhase::kInContact;
}

void ContactApproach::engage(const PathPlan& plan, const ModeInputs& in) {
  contact_.engage(plan, s_, f_d_, in);
  contact_.setLanding(true);
  phase_ = in.contact.touching ? ModePhase::kInContact : ModePhase::kLanding;
}

void ContactApproach::updateSettled(const ModeInputs& in) {
  const bool within = isImpedanceController(contact_.forceLaw())
                          ? std::abs(contact_.forceVelocity()) < 1e-9
                          : std::abs(contact_.forceError()) < config_.settle_error;
  if (!within || !contact_.forceRampDone()) {
    settled_since_ = -1.0;
  } else if (settled_since_ < 0.0) {
    settled_since_ = in.context.t;
  } else if (in.context.t - settled_since_ >= config_.settle_time) {
    settled_ = true;
    contact_.setLanding(false);
  }
}

Vector7d ContactApproach::run(const PathPlan& plan, const ModeInputs& in, ControllerStatus& status,
                              ModeRequest& request) {
  if (phase_ == ModePhase::kLiftOff || phase_ == ModePhase::kTransit) {
    const Vector7d torque = motion_.torque(in, status);
    status.s = s_;
    if (motion_.arrived(in)) {
      if (phase_ == ModePhase::kLiftOff) {
        start(plan, s_, f_d_, in);  // now clear of the skin: the transit
      } else {
        engage(plan, in);
      }
    } else if (motion_.overdue(in.context.t)) {
      request.stop_flags |= kFaultNotArrived;
    }
    return torque;
  }
  const Vector7d torque = contact_.torque(plan, s_, 0.0, in, status);
  if (in.contact.touching) phase_ = ModePhase::kInContact;
  if (!settled_) {
    updateSettled(in);
    if (!in.contact.touching && contact_.descent() > config_.safety.land_max_travel) {
      request.stop_flags |= kFaultNoContact;
    } else if (!settled_ && in.context.t - contact_.engagedAt() > config_.safety.land_timeout) {
      request.stop_flags |= in.contact.touching ? kFaultNotArrived : kFaultNoContact;
    }
  }
  return torque;
}

}  // namespace robdvt
