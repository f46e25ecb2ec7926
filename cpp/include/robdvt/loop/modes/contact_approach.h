// How a contact mode gets the probe onto path point s from wherever it is, shared by LAND and
// SWEEP. In order, each phase only if needed:
//   lift-off  in or near the skin away from s: straight up along −z_P at ≤ the scan speed limit
//             (the probe is never dragged across the skin),
//   transit   free-space minimum-jerk to the hover pose hover_height above F_p(s), the null space
//             pulled to the plan's posture at s,
//   landing   the soft landing of Eq. 4–5 at fixed s, bounded by land_max_travel of descent of
//             the reference while nothing is touched and by land_timeout (a fault, not a silent
//             climb or an endless push; the plain impedance's reference goes deeper than the
//             probe by f_d / K_z once in contact),
//   in contact  force control at fixed s; settled once |e_f| < settle_error for settle_time.
// A probe already within the engage tolerances of the line above F_p(s) (or a contact controller
// engaged at s, e.g. a LAND re-issued in contact) skips straight to landing / in contact, taken
// over where it is (ContactController::engage). F_p(s) here is the path shifted by the contact
// controller's path offset (ContactController::shiftedPathPoint). A mode that moves s in
// contact (SWEEP, INTERACT) enters through takeOverOrStart and runs runHandOver until the
// landing has settled, which tells it once where to start from. Real-time safe.
#pragma once

#include <optional>

#include "robdvt/loop/modes/contact_controller.h"
#include "robdvt/loop/modes/free_space_motion.h"

namespace robdvt {

class ContactApproach {
 public:
  // One tick of runHandOver: the approach's torque and, on the tick the landing settles, the
  // path parameter the mode starts from.
  struct HandOverTick {
    Vector7d torque = Vector7d::Zero();
    std::optional<double> ready_at;
  };

  ContactApproach(const ControllerConfig& config, FreeSpaceMotion& motion,
                  ContactController& contact)
      : config_(config), motion_(motion), contact_(contact) {}

  void start(const PathPlan& plan, double s, double f_d, const ModeInputs& in);
  // Takes the probe over where it is, for a mode that moves s in contact (SWEEP, INTERACT): an
  // engaged contact controller carries on at its s with f_d as its new target; a probe pressing
  // within the engage tolerances of the path's normal line at the closest path point is engaged
  // there. Returns the path parameter taken over at, or nothing: approach and land first.
  std::optional<double> takeOver(const PathPlan& plan, double f_d, const ModeInputs& in);
  Vector7d run(const PathPlan& plan, const ModeInputs& in, ControllerStatus& status,
               ModeRequest& request);
  // For a mode that moves s in contact: takes the probe over where it is (takeOver) and returns
  // the path parameter to start from at once, or else starts the approach to s_start (start),
  // returns nothing and is handingOver() until the landing has settled.
  std::optional<double> takeOverOrStart(const PathPlan& plan, double s_start, double f_d,
                                        const ModeInputs& in);
  // One tick while handingOver(): run(), with status.phase the approach's and motion_done false.
  // On the tick the landing settles, ready_at is where the mode starts and handingOver() ends.
  HandOverTick runHandOver(const PathPlan& plan, const ModeInputs& in, ControllerStatus& status,
                           ModeRequest& request);
  bool handingOver() const { return handing_over_; }

  ModePhase phase() const { return phase_; }
  // The approach is in or at the skin (lift-off, landing, in contact; a mode taken over or
  // handed over stays in contact).
  bool inContactPhase() const;
  bool settled() const { return settled_; }
  double s() const { return s_; }

 private:
  void engage(const PathPlan& plan, const ModeInputs& in);
  void updateSettled(const ModeInputs& in);

  const ControllerConfig& config_;
  FreeSpaceMotion& motion_;
  ContactController& contact_;
  ModePhase phase_ = ModePhase::kNone;
  double s_ = 0.0;
  double f_d_ = 0.0;
  bool settled_ = false;
  bool handing_over_ = false;
  double settled_since_ = -1.0;  // s, start of the current |e_f| < settle_error window
};

}  // namespace robdvt
