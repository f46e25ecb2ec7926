// The hardware seam: a torque-controlled 7-DOF arm shaped like libfranka's torque interface.
// A backend (MujocoRobot here, a libfranka adapter on hardware) is the only code that knows
// where the state comes from. Units SI; frames per DESIGN.md (B base, S F/T sensor, P probe).
#pragma once

#include "robdvt/core/types.h"

namespace robdvt {

// One sample of the robot, as libfranka's franka::RobotState would give it.
struct RobotState {
  double time = 0.0;                        // s since the backend started
  Vector7d q = Vector7d::Zero();            // joint positions, rad
  Vector7d dq = Vector7d::Zero();           // joint velocities, rad/s
  Vector7d tau_J = Vector7d::Zero();        // measured link-side joint torques (incl. gravity), N·m
  Vector7d tau_ext_hat = Vector7d::Zero();  // estimated external joint torques, N·m
  Vector6d O_F_ext_hat_K = Vector6d::Zero();  // external wrench on the robot at P, in B: N, N·m
  Vector6d ft_wrench_S = Vector6d::Zero();  // raw F/T reading: wrench the sensor applies to the
                                            // probe, in S, no payload compensation: N, N·m
};

class RobotInterface {
 public:
  virtual ~RobotInterface() = default;

  // The latest state. Real-time safe.
  virtual const RobotState& state() const = 0;

  // Applies joint torques WITHOUT gravity (the backend adds g(q), as libfranka does) for one
  // control period and advances to the next state. The command must already be safety filtered.
  // Real-time safe.
  virtual void step(const Vector7d& tau_command) = 0;

  // Control period, s.
  virtual double period() const = 0;
};

}  // namespace robdvt
