// robdvt._core: the simulated patient's motion (sim/patient_motion.h) for Python tools.
//   MotionScenarioError: subclass of ValueError, the message names the file and the field.
//   load_motion_scenario(path) -> MotionScenario; parse_motion_scenario(text, source)
//   MotionScenario: .source, .count, .still, len()
//   PatientMotion(scenario, phantom): .pose(t) -> (position, quaternion w, x, y, z) of T_B_A,
//     .displacement(t) -> (translation m, rotation vector rad) of the arm frame K,
//     .note_contact_force(t, force), .reset(), .flinch_firings(i)
// Units SI, robot time in s, positions in B.
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "binders.h"
#include "robdvt/sim/patient_motion.h"
#include "robdvt/sim/phantom.h"

namespace py = pybind11;
using namespace pybind11::literals;

namespace robdvt::bindings {

void bindMotion(py::module_& m) {
  py::register_exception<MotionScenarioError>(m, "MotionScenarioError", PyExc_ValueError);

  py::class_<MotionScenario>(m, "MotionScenario", "A validated motion scenario (scenarios/motion/*.yaml).")
      .def_readonly("source", &MotionScenario::source)
      .def_readonly("count", &MotionScenario::count)
      .def_property_readonly("still", &MotionScenario::still)
      .def("__len__", [](const MotionScenario& s) { return s.count; });
  m.def("load_motion_scenario", &loadMotionScenario, "path"_a,
        "Reads and validates a motion scenario file (MotionScenarioError naming file and field).");
  m.def("parse_motion_scenario", &parseMotionScenario, "text"_a, "source"_a,
        "Validates a motion scenario given as YAML text; `source` names it in errors.");

  py::class_<PatientMotion>(m, "PatientMotion",
                            "A scenario played on a phantom: T_B_A at any robot time (flinches "
                            "fire from note_contact_force).")
      .def(py::init<const MotionScenario&, const Phantom&>(), "scenario"_a, "phantom"_a)
      .def("pose",
           [](const PatientMotion& motion, double t) {
             const Pose pose = motion.pose(t);
             const Eigen::Quaterniond& q = pose.orientation;
             return py::make_tuple(Eigen::Vector3d(pose.position), Eigen::Vector4d(q.w(), q.x(), q.y(), q.z()));
           },
           "t"_a, "T_B_A at robot time t (s): (position m, quaternion w, x, y, z).")
      .def("displacement",
           [](const PatientMotion& motion, double t) {
             const ArmDisplacement d = motion.displacement(t);
             return py::make_tuple(Eigen::Vector3d(d.translation), Eigen::Vector3d(d.rotation));
           },
           "t"_a, "The arm frame's displacement at t: (translation m, rotation vector rad), along "
           "its axes at rest (x along the arm).")
      .def("note_contact_force", &PatientMotion::noteContactForce, "t"_a, "force"_a)
      .def("reset", &PatientMotion::reset)
      .def("flinch_firings", &PatientMotion::flinchFirings, "index"_a);
}

}  // namespace robdvt::bindings
