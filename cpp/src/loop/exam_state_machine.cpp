#include "robdvt/loop/exam_state_machine.h"

#include <algorithm>
#include <cmath>

#include "robdvt/control/cartesian_impedance.h"
#include "robdvt/control/joint_impedance.h"
#include "robdvt/control/payload_compensation.h"
#include "robdvt/loop/faults.h"

namespace robdvt {
namespace {

bool isContactMode(ExamMode mode) { return mode == ExamMode::kLand || mode == ExamMode::kSweep; }

bool insideBox(const Eigen::Vector3d& p, const WorkspaceBox& box) {
  return (p.array() >= box.min.array()).all() && (p.array() <= box.max.array()).all();
}

}  // namespace

void computeTickKinematics(KdlModel& model, const RobotState& state, TickKinematics& kinematics) {
  Eigen::Isometry3d T_B_P;
  model.pose(state.q, T_B_P);
  kinematics.pose.position = T_B_P.translation();
  kinematics.pose.orientation = Eigen::Quaterniond(T_B_P.rotation());
  model.jacobian(state.q, kinematics.jacobian);
  kinematics.twist = kinematics.jacobian * state.dq;
  model.coriolis(state.q, state.dq, kinematics.coriolis);
}

ExamStateMachine::ExamStateMachine(const ControllerConfig& config)
    : config_(config),
      force_law_(ForceControllerType::kProposed, config.force_law),
      contact_filter_(config.contact_filter) {}

bool ExamStateMachine::usesPath() const { return isContactMode(status_.mode); }

void ExamStateMachine::holdHere(ExamMode mode, const RobotState& state,
                                const TickKinematics& kinematics) {
  status_.mode = mode;
  status_.motion_done = true;
  status_.reference = kinematics.pose;
  q_hold_ = state.q;
}

void ExamStateMachine::start(const RobotState& state, const TickKinematics& kinematics) {
  status_ = ControllerStatus{};
  holdHere(ExamMode::kHold, state, kinematics);
}

void ExamStateMachine::startMove(const TickContext& context, const Pose& target, double max_speed,
                                 const RobotState& state, const TickKinematics& kinematics) {
  MotionLimits limits = config_.move_limits;
  if (max_speed > 0.0) limits.max_linear_speed = std::min(max_speed, limits.max_linear_speed);
  move_reference_.start(context.t, kinematics.pose, target, limits);
  q_nullspace_ = state.q;
  status_.motion_done = false;
}

void ExamStateMachine::startContact(const PathModel& path, double s, const RobotState& state,
                                    const TickKinematics& kinematics) {
  const Eigen::Vector3d n_z = kinematics.pose.orientation * Eigen::Vector3d::UnitZ();
  z_f_ = n_z.dot(kinematics.pose.position - path.position(s));
  contact_filter_.reset();
  q_nullspace_ = state.q;
  settled_since_ = -1.0;
}

void ExamStateMachine::retract(std::int32_t flags, const TickContext& context,
                               const RobotState& state, const TickKinematics& kinematics) {
  Pose target = kinematics.pose;
  target.position -= config_.retract_distance * (kinematics.pose.orientation * Eigen::Vector3d::UnitZ());
  startMove(context, target, 0.0, state, kinematics);
  status_.mode = ExamMode::kRetract;
  status_.fault_flags |= flags;
}

void ExamStateMachine::accept(const TickContext& context, const ExamCommand& command,
                              const RobotState& state, const TickKinematics& kinematics) {
  if (status_.mode == ExamMode::kFault && command.mode != ExamMode::kHold) return;
  status_.last_command_id = command.command_id;
  status_.fault_flags = 0;
  if (command.sets_controller && !isContactMode(status_.mode)) {
    ForceLawParams params = config_.force_law;
    if (command.controller_gain > 0.0) params.fundamental_gain = command.controller_gain;
    force_law_ = ForceLaw(command.controller, params);
    status_.controller = command.controller;
  }
  const bool needs_path = command.mode == ExamMode::kLand || command.mode == ExamMode::kSweep;
  if (needs_path && (context.path == nullptr || context.path->empty())) {
    status_.fault_flags |= kFaultNoPath;
    return;
  }
  switch (command.mode) {
    case ExamMode::kHold:
      holdHere(ExamMode::kHold, state, kinematics);
      break;
    case ExamMode::kMove:
      startMove(context, command.target, command.max_speed, state, kinematics);
      status_.mode = ExamMode::kMove;
      break;
    case ExamMode::kLand:
      status_.s = std::clamp(command.s_start, 0.0, 1.0);
      startContact(*context.path, status_.s, state, kinematics);
      status_.mode = ExamMode::kLand;
      status_.f_d = command.f_d;
      s_rate_ = 0.0;
      status_.motion_done = false;
      break;
    case ExamMode::kSweep: {
      if (!isContactMode(status_.mode)) {
        status_.s = std::clamp(command.s_start, 0.0, 1.0);
        startContact(*context.path, status_.s, state, kinematics);
      }
      status_.mode = ExamMode::kSweep;
      status_.f_d = command.f_d;
      s_end_ = std::clamp(command.s_end, 0.0, 1.0);
      const double speed = std::min(command.v_s, config_.max_scan_speed);
      s_rate_ = std::copysign(speed / context.path->pathLength(), s_end_ - status_.s);
      status_.motion_done = false;
      break;
    }
    case ExamMode::kRetract:
      retract(0, context, state, kinematics);
      break;
    default:
      break;
  }
}

void ExamStateMachine::fault(std::int32_t flags, const RobotState& state,
                             const TickKinematics& kinematics) {
  status_.fault_flags |= flags;
  holdHere(ExamMode::kFault, state, kinematics);
}

double ExamStateMachine::measuredContactForce(const RobotState& state,
                                              const TickKinematics& kinematics) const {
  // S and P share their axes (models/panda): the z component is the force along +z_P.
  return environmentWrench(state.ft_wrench_S, kinematics.pose.orientation.toRotationMatrix(),
                           config_.payload)[2];
}

Vector7d ExamStateMachine::moveTorque(const TickContext& context, const RobotState& state,
                                      const TickKinematics& kinematics) {
  CartesianImpedanceInput input;
  input.jacobian = &kinematics.jacobian;
  input.current = kinematics.pose;
  input.twist = kinematics.twist;
  move_reference_.sample(context.t, input.desired, input.desired_twist);
  input.q = state.q;
  input.dq = state.dq;
  input.q_nullspace = q_nullspace_;
  input.coriolis = kinematics.coriolis;
  const CartesianImpedanceOutput output = cartesianImpedanceTorque(input, config_.move);
  status_.reference = input.desired;
  status_.pose_error = output.pose_error;
  status_.motion_done = move_reference_.finished(context.t);
  return output.torque;
}

Vector7d ExamStateMachine::contactTorque(const TickContext& context, const RobotState& state,
                                         const TickKinematics& kinematics) {
  const PathModel& path = *context.path;
  if (status_.mode == ExamMode::kSweep) {
    status_.s += s_rate_ * context.dt;
    if ((s_rate_ >= 0.0 && status_.s >= s_end_) || (s_rate_ < 0.0 && status_.s <= s_end_)) {
      status_.s = s_end_;
      s_rate_ = 0.0;
      status_.motion_done = true;
    }
  }
  const PathSample sample = path.sample(status_.s);
  const Eigen::Vector3d n_z = kinematics.pose.orientation * Eigen::Vector3d::UnitZ();
  const double alpha = contact_filter_.update(status_.f, context.dt);
  CartesianImpedanceGains gains = config_.contact;
  double v_f = 0.0;
  Vector6d feed_forward = Vector6d::Zero();  // wrench on the environment, B
  if (force_law_.type() == ForceControllerType::kImpedance) {
    // Baseline (Dyck et al. 2022): presses with f_d along n_z through a soft spring (100 N/m)
    // towards the path pushed impedance_offset into the skin, reached at v_0; the press is
    // faded in with the contact filter α so that the approach stays soft.
    feed_forward.head<3>() = alpha * status_.f_d * n_z;
    gains.stiffness[2] = config_.impedance_axis_stiffness;
    gains.damping[2] = 2.0 * 0.8 * std::sqrt(config_.impedance_axis_stiffness);
    v_f = std::clamp((config_.impedance_offset - z_f_) / context.dt, -config_.approach_speed,
                     config_.approach_speed);
  } else {
    v_f = blendedForceVelocity(alpha, force_law_.velocity(status_.e_f), config_.approach_speed);
  }
  z_f_ += v_f * context.dt;

  CartesianImpedanceInput input;
  input.jacobian = &kinematics.jacobian;
  input.current = kinematics.pose;
  input.twist = kinematics.twist;
  input.desired.position = sample.position + n_z * z_f_;  // = P_m F_p(s) + n_z (n_z·F_p(s) + z_f)
  input.desired.orientation = sample.orientation;
  input.desired_twist.head<3>() = sample.position_ds * s_rate_ + n_z * v_f;
  input.desired_twist.tail<3>() = sample.angular_rate_ds * s_rate_;
  input.q = state.q;
  input.dq = state.dq;
  input.q_nullspace = q_nullspace_;
  input.coriolis = kinematics.coriolis;
  const CartesianImpedanceOutput output = cartesianImpedanceTorque(input, gains);

  status_.reference = input.desired;
  status_.pose_error = output.pose_error;
  status_.alpha = alpha;
  status_.v_f = v_f;
  const Vector7d torque = output.torque + kinematics.jacobian.transpose() * feed_forward;
  if (status_.mode == ExamMode::kLand && !status_.motion_done) {
    const bool settled = force_law_.type() == ForceControllerType::kImpedance
                             ? std::abs(v_f) < 1e-9
                             : std::abs(status_.e_f) < config_.settle_error;
    if (!settled) {
      settled_since_ = -1.0;
    } else if (settled_since_ < 0.0) {
      settled_since_ = context.t;
    } else if (context.t - settled_since_ >= config_.settle_time) {
      status_.motion_done = true;
    }
  }
  return torque;
}

Vector7d ExamStateMachine::torque(const TickContext& context, const RobotState& state,
                                  const TickKinematics& kinematics) {
  status_.f = measuredContactForce(state, kinematics);
  status_.e_f = status_.f - status_.f_d;
  if (status_.f > config_.max_contact_force && status_.mode != ExamMode::kRetract &&
      status_.mode != ExamMode::kFault) {
    retract(kFaultForceLimit, context, state, kinematics);
  } else if (isContactMode(status_.mode)) {
    if (!insideBox(kinematics.pose.position, config_.workspace)) {
      fault(kFaultWorkspace, state, kinematics);
    } else if (context.commander_silent) {
      retract(kFaultWatchdog, context, state, kinematics);
    }
  }
  switch (status_.mode) {
    case ExamMode::kMove:
    case ExamMode::kRetract:
      return moveTorque(context, state, kinematics);
    case ExamMode::kLand:
    case ExamMode::kSweep:
      return contactTorque(context, state, kinematics);
    default:
      status_.pose_error = poseError(kinematics.pose, status_.reference);
      return jointImpedanceTorque(state.q, state.dq, q_hold_, config_.hold, kinematics.coriolis);
  }
}

}  // namespace robdvt
