// Free-space motion of the probe shared by MOVE, RETRACT and the approach of the contact modes:
// a reference pose held by the Cartesian impedance (config `move` gains) with null-space joint-limit
// avoidance, and the arrival check that makes a motion "done" only where the probe is.
//   transit: minimum-jerk to a goal pose at ≤ a linear speed; the null space is pulled along
//            from the configuration at the start to a goal posture with the same time law.
//   lift:    straight along −z_P at a constant speed; the reference starts f/K_z beyond the probe
//            (where the impedance spring presses with the current contact force f), so leaving
//            the skin unloads the tissue at K_z·speed instead of releasing it at once; or, after
//            the force ceiling fired, at the probe (the spring lets go at once: with the probe's
//            momentum into the skin, a reference that kept pressing with f let the force rise
//            0.4-0.55 N above the ceiling's reading).
// Real-time safe after start*().
#pragma once

#include "robdvt/control/motion_reference.h"
#include "robdvt/loop/modes/exam_mode.h"

namespace robdvt {

class FreeSpaceMotion {
 public:
  explicit FreeSpaceMotion(const ControllerConfig& config) : config_(config) {}

  void startTransit(const ModeInputs& in, const Pose& goal, double max_speed,
                    const Vector7d& q_goal);
  enum class Unloading { kGradual, kAtOnce };
  void startLift(const ModeInputs& in, double distance, double speed,
                 Unloading unloading = Unloading::kGradual);

  Vector7d torque(const ModeInputs& in, ControllerStatus& status);

  bool referenceFinished(double t) const;
  // The reference has ended and the probe is within the arrival tolerances of the goal.
  bool arrived(const ModeInputs& in) const;
  // The reference ended more than arrival_timeout ago.
  bool overdue(double t) const;
  Pose goal() const;

 private:
  enum class Kind { kTransit, kLift };

  const ControllerConfig& config_;
  Kind kind_ = Kind::kTransit;
  MinJerkPoseReference transit_;
  LinearPoseReference lift_;
  Vector7d q_from_ = Vector7d::Zero();
  Vector7d q_goal_ = Vector7d::Zero();
};

}  // namespace robdvt
