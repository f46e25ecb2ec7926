// robdvt._core: Panda + probe kinematics and dynamics (KdlModel) and the joint limits.
//   KdlModel(urdf_path): pose(q) -> (position [3] m in B, quaternion [4] w, x, y, z of B ← P),
//     flange_pose(q), jacobian(q) -> 6×7 (linear rows first, in B, about P's origin),
//     mass_matrix(q) -> 7×7, gravity(q) -> [7] N·m, coriolis(q, dq) -> [7] N·m (C(q, dq)·dq),
//     flange_to_frame(name) -> 4×4 T_F_X.
//   panda_limits() -> dict of numpy arrays: q_min, q_max (rad), dq_max (rad/s), tau_max (N·m),
//     tau_rate_max (N·m/s), ready_pose (rad).
// q and dq are any 7-element array-likes (rad, rad/s). Arrays cross through the buffer protocol
// and numpy's Python API, not pybind11/numpy.h or eigen.h: those of Debian's pybind11 2.10 read
// NumPy 1.x C structures and break on NumPy 2.
#include <pybind11/pybind11.h>

#include <array>
#include <string>

#include "binders.h"
#include "robdvt/robot/kdl_model.h"
#include "robdvt/robot/panda_limits.h"

namespace py = pybind11;
using namespace pybind11::literals;

namespace robdvt::bindings {
namespace {

Vector7d toVector7d(const py::object& values, const char* name) {
  const py::object array =
      py::module_::import("numpy").attr("ascontiguousarray")(values, "dtype"_a = "float64");
  const py::buffer_info info = py::buffer(array).request();
  if (info.ndim != 1 || info.shape[0] != kDof) {
    throw py::value_error(std::string(name) + " must have " + std::to_string(kDof) + " elements");
  }
  return Eigen::Map<const Vector7d>(static_cast<const double*>(info.ptr));
}

// A numpy array copied from a column-major Eigen matrix or vector.
template <typename Derived>
py::object toNumpy(const Eigen::MatrixBase<Derived>& matrix) {
  const auto& m = matrix.derived();
  static_assert(!Derived::IsRowMajor, "column-major storage expected");
  const auto item = static_cast<py::ssize_t>(sizeof(double));
  const py::memoryview view =
      Derived::ColsAtCompileTime == 1
          ? py::memoryview::from_buffer(m.data(), {static_cast<py::ssize_t>(m.rows())}, {item})
          : py::memoryview::from_buffer(m.data(), {static_cast<py::ssize_t>(m.rows()),
                                                   static_cast<py::ssize_t>(m.cols())},
                                        {item, item * static_cast<py::ssize_t>(m.rows())});
  return py::module_::import("numpy").attr("array")(view, "order"_a = "C");  // always a copy
}

py::tuple positionAndQuaternion(const Eigen::Isometry3d& T) {
  const Eigen::Quaterniond rotation(T.linear());
  const Eigen::Vector3d position = T.translation();
  const Eigen::Vector4d wxyz(rotation.w(), rotation.x(), rotation.y(), rotation.z());
  return py::make_tuple(toNumpy(position), toNumpy(wxyz));
}

py::object asArray(const std::array<double, kDof>& values) {
  return toNumpy(Eigen::Map<const Vector7d>(values.data()));
}

void bindKinematics(py::module_& module) {
  py::class_<KdlModel>(module, "KdlModel",
                       "Kinematics and dynamics of the Panda + probe tool from a URDF (KDL). "
                       "Frames: B = panda_link0, F = panda_link8, P = probe_tcp; SI units.")
      .def(py::init<const std::string&>(), py::arg("urdf_path"))
      .def(
          "pose",
          [](KdlModel& self, const py::object& q) {
            Eigen::Isometry3d T_B_P;
            self.pose(toVector7d(q, "q"), T_B_P);
            return positionAndQuaternion(T_B_P);
          },
          py::arg("q"), "T_B_P as (position [3] m, quaternion [4] w, x, y, z).")
      .def(
          "flange_pose",
          [](KdlModel& self, const py::object& q) {
            Eigen::Isometry3d T_B_F;
            self.flangePose(toVector7d(q, "q"), T_B_F);
            return positionAndQuaternion(T_B_F);
          },
          py::arg("q"), "T_B_F as (position [3] m, quaternion [4] w, x, y, z).")
      .def(
          "jacobian",
          [](KdlModel& self, const py::object& q) {
            Jacobian J;
            self.jacobian(toVector7d(q, "q"), J);
            return toNumpy(J);
          },
          py::arg("q"), "6×7 Jacobian of P: linear rows (m/s) then angular (rad/s), in B.")
      .def(
          "mass_matrix",
          [](KdlModel& self, const py::object& q) {
            Matrix7d M;
            self.massMatrix(toVector7d(q, "q"), M);
            return toNumpy(M);
          },
          py::arg("q"), "Joint-space mass matrix M(q), kg·m².")
      .def(
          "gravity",
          [](KdlModel& self, const py::object& q) {
            Vector7d g;
            self.gravity(toVector7d(q, "q"), g);
            return toNumpy(g);
          },
          py::arg("q"), "Gravity torques g(q), N·m.")
      .def(
          "coriolis",
          [](KdlModel& self, const py::object& q, const py::object& dq) {
            Vector7d c;
            self.coriolis(toVector7d(q, "q"), toVector7d(dq, "dq"), c);
            return toNumpy(c);
          },
          py::arg("q"), py::arg("dq"), "Coriolis/centrifugal torques C(q, dq)·dq, N·m.")
      .def(
          "flange_to_frame",
          [](const KdlModel& self, const std::string& frame) {
            return toNumpy(self.flangeToFrame(frame).matrix());
          },
          py::arg("frame"), "T_F_X (4×4) of a tool frame rigidly attached to the flange.")
      .def_property_readonly("urdf_path", &KdlModel::urdfPath);

  module.def(
      "panda_limits",
      [] {
        py::dict limits;
        limits["q_min"] = asArray(kPandaQMin);
        limits["q_max"] = asArray(kPandaQMax);
        limits["dq_max"] = asArray(kPandaDqMax);
        limits["tau_max"] = asArray(kPandaTauMax);
        limits["tau_rate_max"] = asArray(kPandaTauRateMax);
        limits["ready_pose"] = asArray(kPandaReadyPose);
        return limits;
      },
      "Franka Panda limits: q_min, q_max (rad), dq_max (rad/s), tau_max (N·m), tau_rate_max "
      "(N·m/s), ready_pose (rad), as numpy arrays.");
}

}  // namespace

ROBDVT_REGISTER_BINDER(10, bindKinematics);

}  // namespace robdvt::bindings
