// The hardware seam: a torque-controlled 7-DOF arm shaped like libfranka's torque interface.
// A backend (MujocoRobot here, a libfranka adapter on hardware) is the only code that knows
// where the state comes from. Units SI; frames per docs/design.md (B base, S F/T sensor, P probe).
#pragma once

#include <limits>

#include "robdvt/core/pose_math.h"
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

// What a simulated backend knows of the world and a real robot cannot: recorded beside the
// controller's measurements (trace) so that benchmarks score what the patient felt, never read by
// a control law. NaN where unknown (a hardware backend keeps the default).
struct SimulationTruth {
  // N: the tissue's force on the probe along −z_P, i.e. the probe's force on the tissue along
  // +z_P (the quantity the tared F/T contact force f measures), as of the latest state.
  double contact_force = std::numeric_limits<double>::quiet_NaN();
  // T_B_A, the patient's (the phantom's) pose in B (the identity while it holds still), and its
  // twist (linear velocity of A's origin m/s, angular rad/s, in B): sim/patient_motion.h.
  Pose phantom_pose{Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN()),
                    Eigen::Quaterniond(Eigen::Vector4d::Constant(std::numeric_limits<double>::quiet_NaN()))};
  Vector6d phantom_twist = Vector6d::Constant(std::numeric_limits<double>::quiet_NaN());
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

  // Ground truth of a simulated world; all NaN on hardware (the default). Real-time safe.
  virtual SimulationTruth simulationTruth() const { return {}; }
};

}  // namespace robdvt
