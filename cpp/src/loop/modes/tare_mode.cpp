#include "robdvt/loop/modes/tare_mode.h"

#include "robdvt/loop/faults.h"

namespace robdvt {

void TareMode::enter(const ModeInputs& in, ControllerStatus& status) {
  hold_.enter(in, status);
  sum_.setZero();
  samples_ = 0;
  entered_ = in.context.t;
  done_ = false;
  status.motion_done = false;
}

Vector7d TareMode::run(const ModeInputs& in, ControllerStatus& status, ModeRequest& request) {
  const Vector7d torque = hold_.run(in, status, request);
  if (done_) return torque;
  const double elapsed = in.context.t - entered_;
  if (elapsed < config_.tare.settle_time) return torque;
  if (in.contact.external_force.norm() > config_.contact_filter.f_low) {
    request.stop_flags |= kFaultTareInContact;
    return torque;
  }
  sum_ += in.contact.compensated;
  ++samples_;
  if (elapsed >= config_.tare.settle_time + config_.tare.window) {
    offset_ = sum_ / samples_;
    status.motion_done = true;
    done_ = true;
  }
  return torque;
}

}  // namespace robdvt
