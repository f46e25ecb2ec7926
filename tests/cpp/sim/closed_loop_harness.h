// The controller's loop on the simulated world, driven tick by tick from a test: a phantom, the
// robot, the KDL model, a ControlLoop, and helpers to command it and watch every tick.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>
#include <string>
#include <variant>

#include "robdvt/loop/control_loop.h"
#include "robdvt/path/path_model_json.h"
#include "robdvt/sim/mujoco_robot.h"
#include "robdvt/robot/panda_limits.h"
#include "robdvt/sim/mujoco_world.h"
#include "robdvt/sim/phantom_spec.h"

namespace robdvt::testing {

inline const std::string kUrdf = "models/panda/panda.urdf";

// What every tick did, worst case over a stretch of ticks.
struct TickWatch {
  double max_probe_speed = 0.0;       // m/s, ground truth
  double max_true_force = 0.0;        // N, the tissue's normal force (ground truth)
  double max_measured_force_norm = 0.0;  // N, F/T force norm as the controller saw it
  double min_joint_limit_distance = 1e9;  // rad
  bool torques_finite = true;
  double max_torque_ratio = 0.0;      // |tau_i| / tau_max_i of the commanded torque
  int ticks = 0;
};

class ClosedLoop {
 public:
  explicit ClosedLoop(const std::string& phantom = "models/phantoms/default.yaml",
                      const ControllerConfig& config = defaultControllerConfig())
      : config_(config) {
    const PhantomSpec spec = loadPhantomSpec(phantom);
    world_ = std::make_unique<MujocoWorld>(spec);
    world_->setConfiguration(toVector7d(kPandaReadyPose));
    robot_ = std::make_unique<MujocoRobot>(*world_, kUrdf, robotSimNoise(spec));
    model_ = std::make_unique<KdlModel>(kUrdf);
    loop_ = std::make_unique<ControlLoop>(*robot_, *model_, config_);
    samples_ = &loop_->attachOutput();
  }

  // Plans `path` as the bridge does and hands it to the loop (fails the test if unreachable).
  void usePlannedPath(const std::string& json) {
    path_ = PathModel(loadPathModelJson(json));
    auto plan = planPathReachability(*model_, path_, robot_->state().q, config_.reachability);
    ASSERT_TRUE(std::holds_alternative<PathPlan>(plan)) << std::get<std::string>(plan);
    usePlan(std::get<PathPlan>(plan));
  }
  // Hands the path to the loop without the reachability check (as the old controller did).
  void useUnplannedPath(const std::string& json) {
    path_ = PathModel(loadPathModelJson(json));
    usePlan(unplannedPath(path_, robot_->state().q));
  }
  void usePlan(const PathPlan& plan) {
    ASSERT_TRUE(loop_->pathInbox().tryPush(plan));
    tick();
    ASSERT_EQ(loop_->path().id(), plan.path.id());
  }

  // Sends a command (the next id) and runs the tick that takes it.
  void command(ExamCommand command) {
    command.command_id = ++command_id_;
    ASSERT_TRUE(loop_->inbox().tryPush(command));
    tick();
    ASSERT_EQ(loop_->status().last_command_id, command_id_)
        << examModeName(command.mode) << " not taken in " << examModeName(loop_->status().mode)
        << " with fault flags " << loop_->status().fault_flags;
  }

  // One tick, with a heartbeat of the commander (unless silenced) and the watch updated.
  void tick() {
    if (heartbeats_) loop_->noteCommander(true, robot_->state().time);
    loop_->tick();
    TickSample sample;
    while (samples_->tryPop(sample)) {
      watch_.torques_finite = watch_.torques_finite && sample.tau_command.allFinite();
      for (int j = 0; j < kDof; ++j) {
        watch_.max_torque_ratio =
            std::max(watch_.max_torque_ratio, std::abs(sample.tau_command[j]) / kPandaTauMax[j]);
      }
    }
    const Vector6d twist = world_->probeTwist();
    watch_.max_probe_speed = std::max(watch_.max_probe_speed, twist.head<3>().norm());
    watch_.max_true_force = std::max(watch_.max_true_force, world_->tissueContact().normal_force);
    watch_.max_measured_force_norm =
        std::max(watch_.max_measured_force_norm, std::abs(loop_->status().f));
    watch_.min_joint_limit_distance =
        std::min(watch_.min_joint_limit_distance, loop_->status().joint_limit_distance);
    ++watch_.ticks;
  }

  // Ticks until `done` (or `limit` s of robot time); returns the robot time spent.
  double runUntil(const std::function<bool()>& done, double limit) {
    const double start = robot_->state().time;
    while (!done() && robot_->state().time - start < limit) tick();
    return robot_->state().time - start;
  }
  double runUntilDone(double limit) {
    return runUntil([this] { return loop_->status().motion_done; }, limit);
  }
  void run(double seconds) {
    runUntil([] { return false; }, seconds);
  }

  // Zeroes the F/T where the probe is (in free space), as every workflow does before a contact
  // phase (the default sensor starts with a bias of 0.6 N along z_S).
  void tare() {
    command(simple(ExamMode::kTare));
    ASSERT_LT(runUntilDone(5.0), 5.0) << "TARE did not finish";
    ASSERT_EQ(status().fault_flags, 0);
  }

  static ExamCommand move(const Pose& target) {
    ExamCommand c;
    c.mode = ExamMode::kMove;
    c.target = target;
    return c;
  }
  static ExamCommand land(double f_d, double s = 0.0) {
    ExamCommand c;
    c.mode = ExamMode::kLand;
    c.f_d = f_d;
    c.s_start = s;
    return c;
  }
  static ExamCommand sweep(double f_d, double v_s, double s_start, double s_end) {
    ExamCommand c;
    c.mode = ExamMode::kSweep;
    c.f_d = f_d;
    c.v_s = v_s;
    c.s_start = s_start;
    c.s_end = s_end;
    return c;
  }
  static ExamCommand simple(ExamMode mode) {
    ExamCommand c;
    c.mode = mode;
    return c;
  }
  // The pose `height` above path point s (probe axis into the skin), as planned (flip applied).
  Pose above(double s, double height) const {
    const Eigen::Quaterniond q = loop_->plan().orientation(s);
    return {path_.position(s) - height * (q * Eigen::Vector3d::UnitZ()), q};
  }

  void resetWatch() { watch_ = TickWatch{}; }
  // Stops (false) or resumes the commander's heartbeat sent with every tick.
  void heartbeats(bool on) { heartbeats_ = on; }
  const TickWatch& watch() const { return watch_; }
  const ControllerStatus& status() const { return loop_->status(); }
  double time() const { return robot_->state().time; }

  ControllerConfig config_;
  std::unique_ptr<MujocoWorld> world_;
  std::unique_ptr<MujocoRobot> robot_;
  std::unique_ptr<KdlModel> model_;
  std::unique_ptr<ControlLoop> loop_;
  PathModel path_;
  std::int64_t command_id_ = 0;

 private:
  ControlLoop::SampleQueue* samples_ = nullptr;
  TickWatch watch_;
  bool heartbeats_ = true;
};

}  // namespace robdvt::testing
