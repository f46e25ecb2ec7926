// robdvt._core: what the controller and its clients must agree on, defined once in C++.
//   FAULTS: tuple of Fault(name, flag, description), the bits of controller_status_t.fault_flags;
//   fault_names(flags) -> [names]; EXAM_MODES, MODE_PHASES, FORCE_CONTROLLERS: the mode, phase
//   and force-law names of EXAM_COMMAND and CONTROLLER_STATUS; plan_path_reachability(model, urdf_path, q_seed, config_path=None) ->
//   PathPlanResult (what the controller decides when it receives the path; raises ValueError
//   with the controller's reason when the path is unreachable); controller_limits(config_path)
//   -> ControllerLimits, the safety limits a command is validated against;
//   READY_POSE, the configuration the simulated robot starts in (rad);
//   virtual_fixture_params(config_path) -> VirtualFixtureParams, INTERACT's Eq. 7–8 parameters
//   (control/virtual_fixture.h), and VirtualFixture, those laws integrated as INTERACT does;
//   path_offset_limits(config_path) -> PathOffsetLimits and PathOffsetLimiter, the limiter of
//   the contact modes' path offset (control/path_offset_limiter.h);
//   REJECTION_KINDS: tuple of RejectionKind(name, value, description), the values of
//   controller_status_t.command_rejection_kind; check_exam_command(encoded, config_path=None) ->
//   CommandRefusal | None, the controller's own decoding, validation and limits applied to an
//   encoded exam_command_t (what the LCM bridge does before the CommandArbiter);
//   channels.ROBOT_STATE …
//   VESSEL_OBS, PEDAL, SIM_OPERATOR_WRENCH, the LCM channel names (lcm/channels.h).
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <optional>
#include <stdexcept>
#include <string>
#include <variant>
#include <vector>

#include "binders.h"
#include "robdvt/core/data_paths.h"
#include "robdvt/lcm/lcm_bridge.h"
#include "robdvt/lcm/channels.h"
#include "robdvt/loop/controller_config.h"
#include "robdvt/loop/command_rejection.h"
#include "robdvt/loop/exam_command.h"
#include "robdvt/loop/faults.h"
#include "robdvt/loop/tick_types.h"
#include "robdvt/robot/panda_limits.h"
#include "robdvt/robot/path_reachability.h"

namespace py = pybind11;

namespace robdvt::bindings {
namespace {

ControllerConfig configFrom(const std::optional<std::string>& path) {
  return path ? loadControllerConfig(*path) : loadControllerConfig(dataPath("config/controller.yaml"));
}

struct PathPlanResult {
  bool flipped;
  double min_margin;           // rad
  double min_manipulability;
  Eigen::MatrixXd postures;    // samples × 7, rad
  Eigen::VectorXd speed_limits;  // m/s per sample
};

}  // namespace

void bindController(py::module_& m) {
  py::class_<FaultInfo>(m, "Fault", "One bit of controller_status_t.fault_flags.")
      .def_property_readonly("name", [](const FaultInfo& f) { return std::string(f.name); })
      .def_property_readonly("flag", [](const FaultInfo& f) { return static_cast<int>(f.flag); })
      .def_property_readonly("description",
                             [](const FaultInfo& f) { return std::string(f.description); })
      .def("__repr__", [](const FaultInfo& f) {
        return "Fault(" + std::string(f.name) + ", " + std::to_string(f.flag) + ")";
      });
  py::tuple faults(kFaults.size());
  for (std::size_t i = 0; i < kFaults.size(); ++i) faults[i] = py::cast(kFaults[i]);
  m.attr("FAULTS") = faults;
  m.def(
      "fault_names",
      [](std::int32_t flags) {
        std::vector<std::string> names;
        for (const FaultInfo& fault : kFaults) {
          if (flags & fault.flag) names.emplace_back(fault.name);
        }
        return names;
      },
      py::arg("flags"), "Names of the faults set in a fault_flags bit set.");

  py::class_<RejectionKindInfo>(m, "RejectionKind",
                                "One value of controller_status_t.command_rejection_kind.")
      .def_property_readonly("name", [](const RejectionKindInfo& k) { return std::string(k.name); })
      .def_property_readonly("value",
                             [](const RejectionKindInfo& k) { return static_cast<int>(k.kind); })
      .def_property_readonly("description",
                             [](const RejectionKindInfo& k) { return std::string(k.description); })
      .def("__repr__", [](const RejectionKindInfo& k) {
        return "RejectionKind(" + std::string(k.name) + ", " +
               std::to_string(static_cast<int>(k.kind)) + ")";
      });
  py::tuple kinds(kRejectionKinds.size());
  for (std::size_t i = 0; i < kRejectionKinds.size(); ++i) kinds[i] = py::cast(kRejectionKinds[i]);
  m.attr("REJECTION_KINDS") = kinds;

  py::class_<CommandRejection>(m, "CommandRefusal", "Why the controller would drop an EXAM_COMMAND.")
      .def_property_readonly("kind",
                             [](const CommandRejection& r) { return std::string(rejectionKindName(r.kind)); })
      .def_readonly("reason", &CommandRejection::reason)
      .def("__repr__", [](const CommandRejection& r) {
        return "CommandRefusal(" + std::string(rejectionKindName(r.kind)) + ": " + r.reason + ")";
      });
  m.def(
      "check_exam_command",
      [](const py::bytes& encoded, const std::optional<std::string>& config_path)
          -> std::optional<CommandRejection> {
        const std::string bytes = encoded;
        auto decoded = decodeExamCommand(bytes.data(), static_cast<int>(bytes.size()),
                                         configFrom(config_path));
        if (auto* refusal = std::get_if<CommandRejection>(&decoded)) return *refusal;
        return std::nullopt;
      },
      py::arg("encoded"), py::arg("config_path") = py::none(),
      "The controller's check of an encoded exam_command_t against a controller config (default: "
      "config/controller.yaml): None when the LCM bridge would pass it on to the arbiter, else "
      "the CommandRefusal it would name in CONTROLLER_STATUS.");

  std::vector<std::string> modes;
  for (ExamMode mode : {ExamMode::kHold, ExamMode::kMove, ExamMode::kLand, ExamMode::kSweep,
                        ExamMode::kInteract, ExamMode::kRetract, ExamMode::kFault, ExamMode::kTare}) {
    modes.emplace_back(examModeName(mode));
  }
  m.attr("EXAM_MODES") = py::tuple(py::cast(modes));
  std::vector<std::string> phases;
  for (ModePhase phase : {ModePhase::kNone, ModePhase::kLiftOff, ModePhase::kTransit,
                          ModePhase::kLanding, ModePhase::kInContact, ModePhase::kSweeping,
                          ModePhase::kRetract, ModePhase::kGuiding, ModePhase::kPressing}) {
    phases.emplace_back(modePhaseName(phase));
  }
  m.attr("MODE_PHASES") = py::tuple(py::cast(phases));
  py::module_ channels = m.def_submodule("channels", "The LCM channel names (docs/design.md \"LCM\").");
  channels.attr("ROBOT_STATE") = kRobotStateChannel;
  channels.attr("CONTROLLER_STATUS") = kControllerStatusChannel;
  channels.attr("EXAM_COMMAND") = kExamCommandChannel;
  channels.attr("PATH_MODEL") = kPathModelChannel;
  channels.attr("US_FRAME") = kUsFrameChannel;
  channels.attr("CAMERA_RGBD") = kCameraRgbdChannel;
  channels.attr("CAMERA_REQUEST") = kCameraRequestChannel;
  channels.attr("VESSEL_OBS") = kVesselObsChannel;
  channels.attr("PEDAL") = kPedalChannel;
  channels.attr("SIM_OPERATOR_WRENCH") = kSimOperatorWrenchChannel;
  channels.attr("EXAM_EVENT") = kExamEventChannel;
  channels.attr("LOCKSTEP_ACK") = kLockstepAckChannel;
  channels.attr("PHANTOM_TRUTH") = kPhantomTruthChannel;
  channels.attr("PATH_OFFSET") = kPathOffsetChannel;
  std::vector<std::string> controllers;
  for (ForceControllerType type : kForceControllerTypes) {
    controllers.emplace_back(forceControllerName(type));
  }
  m.attr("FORCE_CONTROLLERS") = py::tuple(py::cast(controllers));

  py::class_<SafetyParams>(m, "ControllerLimits",
                           "Safety limits of config/controller.yaml that every command obeys (SI).")
      .def_readonly("max_contact_force", &SafetyParams::max_contact_force)
      .def_readonly("max_scan_speed", &SafetyParams::max_scan_speed)
      .def_readonly("max_contact_probe_speed", &SafetyParams::max_contact_probe_speed)
      .def_readonly("max_free_probe_speed", &SafetyParams::max_free_probe_speed)
      .def_readonly("commander_timeout", &SafetyParams::commander_timeout)
      .def_readonly("retract_distance", &SafetyParams::retract_distance)
      .def_readonly("joint_limit_margin", &SafetyParams::joint_limit_margin)
      .def_readonly("tracking_position", &SafetyParams::tracking_position)
      .def_readonly("tracking_orientation", &SafetyParams::tracking_orientation);
  m.def(
      "controller_limits",
      [](const std::optional<std::string>& config_path) { return configFrom(config_path).safety; },
      py::arg("config_path") = py::none(),
      "The safety limits of a controller config (default: config/controller.yaml).");
  m.def(
      "min_contact_force",
      [](const std::optional<std::string>& config_path) { return configFrom(config_path).contact_filter.f_high; },
      py::arg("config_path") = py::none(),
      "The least f_d a LAND or SWEEP accepts, N: contact_filter.f_high (Eq. 4), where contact is established.");
  m.def(
      "max_force_rate",
      [](const std::optional<std::string>& config_path) { return configFrom(config_path).approach.max_force_rate; },
      py::arg("config_path") = py::none(),
      "The contact controller's f_d ramp, N/s (approach.max_force_rate): a new f_d is reached no faster.");

  py::class_<VirtualFixtureParams>(
      m, "VirtualFixtureParams",
      "INTERACT's virtual fixture (paper Eq. 7–8) of a controller config, SI units "
      "(cpp/include/robdvt/control/virtual_fixture.h).")
      .def_readonly("interaction_bandwidth", &VirtualFixtureParams::interaction_bandwidth)
      .def_readonly("path_dead_zone", &VirtualFixtureParams::path_dead_zone)
      .def_readonly("path_force_limit", &VirtualFixtureParams::path_force_limit)
      .def_readonly("path_gain", &VirtualFixtureParams::path_gain)
      .def_readonly("max_path_speed", &VirtualFixtureParams::max_path_speed)
      .def_readonly("max_path_acceleration", &VirtualFixtureParams::max_path_acceleration)
      .def_readonly("force_dead_zone", &VirtualFixtureParams::force_dead_zone)
      .def_readonly("force_force_limit", &VirtualFixtureParams::force_force_limit)
      .def_readonly("force_gain", &VirtualFixtureParams::force_gain)
      .def_readonly("f_min", &VirtualFixtureParams::f_min)
      .def_readonly("f_max", &VirtualFixtureParams::f_max);
  py::class_<VirtualFixture>(m, "VirtualFixture",
                             "Eq. 7–8 integrated tick by tick as the controller's INTERACT does "
                             "(control/virtual_fixture.h): forces and directions in B, SI units.")
      .def(py::init<const VirtualFixtureParams&>(), py::arg("params"))
      .def("reset", &VirtualFixture::reset, py::arg("s"), py::arg("f_d"), py::arg("f_i"))
      .def("update", &VirtualFixture::update, py::arg("f_i"), py::arg("tangent"), py::arg("axis"),
           py::arg("pedal_pressed"), py::arg("path_length"), py::arg("speed_limit"), py::arg("dt"))
      .def_property_readonly("s", &VirtualFixture::s)
      .def_property_readonly("path_speed", &VirtualFixture::pathSpeed)
      .def_property_readonly("desired_force", &VirtualFixture::desiredForce)
      .def_property_readonly("filtered_force", &VirtualFixture::filteredForce);
  m.def(
      "virtual_fixture_params",
      [](const std::optional<std::string>& config_path) {
        return configFrom(config_path).interact.fixture;
      },
      py::arg("config_path") = py::none(),
      "The virtual fixture parameters of a controller config (default: config/controller.yaml).");

  py::class_<PathOffsetLimits>(m, "PathOffsetLimits",
                               "The controller's limits of the path offset (PATH_OFFSET), "
                               "config path_offset.")
      .def_readonly("max_rate", &PathOffsetLimits::max_rate)
      .def_readonly("max_total", &PathOffsetLimits::max_total);
  m.def(
      "path_offset_limits",
      [](const std::optional<std::string>& config_path) {
        return configFrom(config_path).path_offset;
      },
      py::arg("config_path") = py::none(),
      "The path offset's limits of a controller config (default: config/controller.yaml).");
  py::class_<PathOffsetLimiter>(m, "PathOffsetLimiter",
                                "The controller's path-offset limiter (control/path_offset_limiter.h),"
                                " stepped as the tick does: offsets (lateral, depth) in m.")
      .def(py::init<const PathOffsetLimits&>(), py::arg("limits"))
      .def("want",
           [](PathOffsetLimiter& limiter, double lateral, double depth, std::int64_t clears) {
             return limiter.want(Eigen::Vector2d(lateral, depth), clears);
           },
           py::arg("lateral"), py::arg("depth"), py::arg("clears"))
      .def("step", &PathOffsetLimiter::step, py::arg("dt"))
      .def("clear", &PathOffsetLimiter::clear)
      .def_property_readonly("offset", &PathOffsetLimiter::offset)
      .def_property_readonly("clears", &PathOffsetLimiter::clears);

  m.attr("READY_POSE") = toVector7d(kPandaReadyPose);  // rad: where the controller starts

  py::class_<PathPlanResult>(m, "PathPlanResult", "How the controller would follow a path.")
      .def_readonly("flipped", &PathPlanResult::flipped)
      .def_readonly("min_margin", &PathPlanResult::min_margin)
      .def_readonly("min_manipulability", &PathPlanResult::min_manipulability)
      .def_readonly("postures", &PathPlanResult::postures)
      .def_readonly("speed_limits", &PathPlanResult::speed_limits);
  m.def(
      "plan_path_reachability",
      [](const PathModel& path, const std::string& urdf_path, const Vector7d& q_seed,
         const std::optional<std::string>& config_path) {
        KdlModel model(urdf_path);
        auto result = planPathReachability(model, path, q_seed, configFrom(config_path).reachability);
        if (auto* reason = std::get_if<std::string>(&result)) throw std::invalid_argument(*reason);
        const PathPlan& plan = std::get<PathPlan>(result);
        PathPlanResult out{plan.flipped, plan.min_margin, plan.min_manipulability,
                           Eigen::MatrixXd(plan.samples, kDof), Eigen::VectorXd(plan.samples)};
        for (int k = 0; k < plan.samples; ++k) {
          out.postures.row(k) = plan.posture[k].transpose();
          out.speed_limits[k] = plan.speed_limit[k];
        }
        return out;
      },
      py::arg("path"), py::arg("urdf_path"), py::arg("q_seed"), py::arg("config_path") = py::none(),
      "The controller's reachability check of a path from configuration q_seed (rad); "
      "ValueError with its reason when unreachable.");
}

}  // namespace robdvt::bindings
