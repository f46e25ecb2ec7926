// robdvt._core: the path model (cpp/include/robdvt/path/). Evaluations take a float or a 1-D array
// of s and return one row per s; quaternions are (w, x, y, z).
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <chrono>
#include <cstring>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "binders.h"
#include "robdvt/path/path_model.h"
#include "robdvt/path/path_model_json.h"
#include "robdvt/lcm/path_model_lcm.h"
#include "robdvt/path/path_model_validation.h"

namespace py = pybind11;

namespace robdvt::bindings {
namespace {

using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

// Applies fn(s, out[columns]) to every s: a float gives shape (columns,), an array (N, columns).
template <typename Fn>
py::array_t<double> overS(const DoubleArray& s, int columns, Fn&& fn) {
  if (s.ndim() > 1) throw std::invalid_argument("s: expected a float or a 1-D array");
  const auto n = static_cast<py::ssize_t>(s.size());
  std::vector<py::ssize_t> shape;
  if (s.ndim() == 1) shape.push_back(n);
  shape.push_back(columns);
  py::array_t<double> out(shape);
  const double* in = s.data();
  double* values = out.mutable_data();
  for (py::ssize_t k = 0; k < n; ++k) fn(in[k], values + k * columns);
  return out;
}

void put(const Eigen::Vector3d& v, double* out) { std::memcpy(out, v.data(), 3 * sizeof(double)); }
void put(const Eigen::Vector4d& v, double* out) { std::memcpy(out, v.data(), 4 * sizeof(double)); }
void put(const Eigen::Quaterniond& q, double* out) {
  out[0] = q.w();
  out[1] = q.x();
  out[2] = q.y();
  out[3] = q.z();
}

py::array_t<double> weightsToArray(const std::vector<double>& weights) {
  if (weights.size() % 3 != 0) return py::array_t<double>(static_cast<py::ssize_t>(weights.size()), weights.data());
  const auto n = static_cast<py::ssize_t>(weights.size() / 3);
  return py::array_t<double>({py::ssize_t{3}, n}, weights.data());
}

std::vector<double> weightsFromArray(const DoubleArray& weights) {
  return std::vector<double>(weights.data(), weights.data() + weights.size());
}

py::dict closestToDict(const PathClosestPoint& c) {
  py::dict d;
  d["s"] = c.s;
  d["distance"] = c.distance;
  d["position"] = c.position;
  d["evaluations"] = c.evaluations;
  return d;
}

// Mean wall time per call of the C++ evaluations, µs (the model's own loop, no Python in between).
py::dict benchmark(const PathModel& model, int calls) {
  if (calls < 1) throw std::invalid_argument("calls: must be ≥ 1");
  using Clock = std::chrono::steady_clock;
  const auto us_per_call = [calls](Clock::time_point t0) {
    return std::chrono::duration<double, std::micro>(Clock::now() - t0).count() / calls;
  };
  const auto s_of = [calls](int k) { return (k + 0.5) / calls; };
  double sink = 0.0;
  auto t0 = Clock::now();
  for (int k = 0; k < calls; ++k) sink += model.position(s_of(k)).x();
  const double position_us = us_per_call(t0);
  t0 = Clock::now();
  for (int k = 0; k < calls; ++k) {
    const PathSample p = model.sample(s_of(k));
    sink += p.position.x() + p.position_ds.x() + p.orientation.w() + p.orientation_ds[0] + p.angular_rate_ds.x();
  }
  const double sample_us = us_per_call(t0);
  // Closest-point queries from points 2 mm off the path, hinted by the true s as a 1 kHz loop would.
  std::vector<Eigen::Vector3d> points(static_cast<std::size_t>(calls));
  for (int k = 0; k < calls; ++k) {
    Eigen::Vector3d p, dp;
    model.positionAndDerivative(s_of(k), p, dp);
    const Eigen::Vector3d off = dp.unitOrthogonal();
    points[static_cast<std::size_t>(k)] = p + 0.002 * off;
  }
  t0 = Clock::now();
  for (int k = 0; k < calls; ++k) sink += model.closestPoint(points[k], s_of(k) + 0.002, 0.02).s;
  const double local_us = us_per_call(t0);
  t0 = Clock::now();
  for (int k = 0; k < calls; ++k) sink += model.closestPoint(points[k]).s;
  const double global_us = us_per_call(t0);
  py::dict d;
  d["position_us"] = position_us;
  d["sample_us"] = sample_us;
  d["closest_local_us"] = local_us;
  d["closest_global_us"] = global_us;
  d["checksum"] = sink;
  return d;
}

}  // namespace

void bindPath(py::module_& m) {
  m.attr("PATH_MAX_KERNELS") = kPathMaxKernels;
  m.attr("PATH_MAX_SOURCE_LENGTH") = kPathMaxSourceLength;
  m.attr("PATH_MIN_LENGTH") = kPathMinLength;
  m.attr("PATH_MAX_LENGTH") = kPathMaxLength;
  m.attr("PATH_MODEL_FORMAT") = kPathModelFormat;

  py::class_<PathKernelLayout>(m, "PathKernelLayout", "One kernel group: count, width factor h, truncation theta.")
      .def(py::init<>())
      .def(py::init([](int count, double h, double theta) { return PathKernelLayout{count, h, theta}; }),
           py::arg("count"), py::arg("h"), py::arg("theta"))
      .def_readwrite("count", &PathKernelLayout::count)
      .def_readwrite("h", &PathKernelLayout::h)
      .def_readwrite("theta", &PathKernelLayout::theta)
      .def("__repr__", [](const PathKernelLayout& l) {
        return "PathKernelLayout(count=" + std::to_string(l.count) + ", h=" + std::to_string(l.h) +
               ", theta=" + std::to_string(l.theta) + ")";
      });

  py::class_<PathModelData>(m, "PathModelData",
                            "Plain-array form of a path model (path_model_t, JSON). Weights are (3, n) arrays.")
      .def(py::init<>())
      .def_readwrite("id", &PathModelData::id)
      .def_readwrite("source", &PathModelData::source)
      .def_readwrite("path_length", &PathModelData::path_length)
      .def_readwrite("modulation_a", &PathModelData::modulation_a)
      .def_readwrite("position_kernels", &PathModelData::position_kernels)
      .def_readwrite("orientation_kernels", &PathModelData::orientation_kernels)
      .def_property(
          "weights_position", [](const PathModelData& d) { return weightsToArray(d.weights_position); },
          [](PathModelData& d, const DoubleArray& w) { d.weights_position = weightsFromArray(w); })
      .def_property(
          "weights_orientation", [](const PathModelData& d) { return weightsToArray(d.weights_orientation); },
          [](PathModelData& d, const DoubleArray& w) { d.weights_orientation = weightsFromArray(w); })
      .def_readwrite("x0", &PathModelData::x0)
      .def_readwrite("xg", &PathModelData::xg)
      .def_readwrite("eq0", &PathModelData::eq0)
      .def_readwrite("eqg", &PathModelData::eqg)
      .def_readwrite("qg", &PathModelData::qg);

  py::class_<WorkspaceBox>(m, "WorkspaceBox", "Axis-aligned box in B, m (default: docs/design.md's workspace).")
      .def(py::init<>())
      .def(py::init([](const Eigen::Vector3d& min, const Eigen::Vector3d& max) { return WorkspaceBox{min, max}; }),
           py::arg("min"), py::arg("max"))
      .def_readwrite("min", &WorkspaceBox::min)
      .def_readwrite("max", &WorkspaceBox::max)
      .def("contains", &WorkspaceBox::contains, py::arg("point"))
      .def("__repr__", [](const WorkspaceBox& b) {
        return "WorkspaceBox(min=[" + std::to_string(b.min.x()) + ", " + std::to_string(b.min.y()) + ", " +
               std::to_string(b.min.z()) + "], max=[" + std::to_string(b.max.x()) + ", " +
               std::to_string(b.max.y()) + ", " + std::to_string(b.max.z()) + "])";
      });

  m.def("check_path_model_structure", &checkPathModelStructure, py::arg("data"),
        "Reason the model's arrays/parameters are malformed, or None.");
  m.def("validate_path_model", &validatePathModel, py::arg("data"), py::arg("workspace") = WorkspaceBox(),
        "Reason to reject the model (structure, workspace, arc-length parameterisation), or None.");
  m.def(
      "path_model_data_from_json",
      [](const std::string& text) {
        try {
          return pathModelDataFromJson(text);
        } catch (const std::runtime_error& error) {
          throw py::value_error(error.what());
        }
      },
      py::arg("text"), "Parses the model file's text; ValueError names the bad field.");
  m.def("path_model_data_to_json", &pathModelDataToJson, py::arg("data"));
  m.def(
      "path_model_data_from_lcm",
      [](const py::bytes& encoded) {
        const std::string buffer = encoded;
        PathModelData data;
        if (const auto problem = decodePathModelMessage(buffer.data(), buffer.size(), data)) {
          throw py::value_error(*problem);
        }
        return data;
      },
      py::arg("encoded"), "Decodes a path_model_t with the C++ decoder (decodePathModelMessage).");
  m.def(
      "path_model_data_to_lcm",
      [](const PathModelData& data, std::int64_t utime) {
        const robdvt_lcm::path_model_t message = pathModelDataToLcm(data, utime);
        std::string buffer(static_cast<std::size_t>(message.getEncodedSize()), '\0');
        message.encode(buffer.data(), 0, static_cast<int>(buffer.size()));
        return py::bytes(buffer);
      },
      py::arg("data"), py::arg("utime"), "Encodes a path_model_t with the C++ LCM type.");

  py::class_<PathModel>(m, "PathModel", "The 6D path model F_p(s), F_Q(s) on s in [0, 1] (C++ evaluator).")
      .def(py::init<>())
      .def(py::init<const PathModelData&>(), py::arg("data"), "ValueError with the reason if data is malformed.")
      .def("data", &PathModel::data)
      .def_property_readonly("empty", &PathModel::empty)
      .def_property_readonly("id", &PathModel::id)
      .def_property_readonly("source", [](const PathModel& p) { return std::string(p.source()); })
      .def_property_readonly("path_length", &PathModel::pathLength)
      .def_property_readonly("modulation_a", &PathModel::modulationA)
      .def_property_readonly("position_kernel_count", &PathModel::positionKernelCount)
      .def_property_readonly("orientation_kernel_count", &PathModel::orientationKernelCount)
      .def(
          "position",
          [](const PathModel& p, const DoubleArray& s) {
            return overS(s, 3, [&p](double si, double* out) { put(p.position(si), out); });
          },
          py::arg("s"), "F_p(s), m, B: (3,) or (N, 3).")
      .def(
          "position_ds",
          [](const PathModel& p, const DoubleArray& s) {
            return overS(s, 3, [&p](double si, double* out) {
              Eigen::Vector3d x, dx;
              p.positionAndDerivative(si, x, dx);
              put(dx, out);
            });
          },
          py::arg("s"), "dF_p/ds, m per unit s.")
      .def(
          "orientation",
          [](const PathModel& p, const DoubleArray& s) {
            return overS(s, 4, [&p](double si, double* out) { put(p.orientation(si), out); });
          },
          py::arg("s"), "F_Q(s), (w, x, y, z): (4,) or (N, 4).")
      .def(
          "orientation_ds",
          [](const PathModel& p, const DoubleArray& s) {
            return overS(s, 4, [&p](double si, double* out) { put(p.sample(si).orientation_ds, out); });
          },
          py::arg("s"), "dF_Q/ds, (w, x, y, z) per unit s.")
      .def(
          "angular_rate_ds",
          [](const PathModel& p, const DoubleArray& s) {
            return overS(s, 3, [&p](double si, double* out) { put(p.sample(si).angular_rate_ds, out); });
          },
          py::arg("s"), "ω_s = 2·vec(dF_Q/ds ⊗ conj(F_Q)), rad per unit s, B.")
      .def(
          "closest_s",
          [](const PathModel& p, const DoubleArray& points, std::optional<double> hint, double window) {
            if (points.ndim() < 1 || points.ndim() > 2 || points.shape(points.ndim() - 1) != 3) {
              throw std::invalid_argument("points: expected shape (3,) or (N, 3)");
            }
            const auto query = [&](const double* xyz) {
              const Eigen::Vector3d point(xyz[0], xyz[1], xyz[2]);
              return hint ? p.closestPoint(point, *hint, window).s : p.closestPoint(point).s;
            };
            if (points.ndim() == 1) return py::object(py::float_(query(points.data())));
            py::array_t<double> out(points.shape(0));
            for (py::ssize_t k = 0; k < points.shape(0); ++k) out.mutable_data()[k] = query(points.data() + 3 * k);
            return py::object(out);
          },
          py::arg("points"), py::arg("hint") = std::nullopt, py::arg("window") = 0.05,
          "s of the closest path point to each point (global search, or within hint ± window).")
      .def(
          "closest_point",
          [](const PathModel& p, const Eigen::Vector3d& point, std::optional<double> hint, double window) {
            return closestToDict(hint ? p.closestPoint(point, *hint, window) : p.closestPoint(point));
          },
          py::arg("point"), py::arg("hint") = std::nullopt, py::arg("window") = 0.05,
          "{'s', 'distance', 'position', 'evaluations'} of the closest path point.")
      .def(
          "validate",
          [](const PathModel& p, const WorkspaceBox& workspace) { return validatePathModel(p.data(), workspace); },
          py::arg("workspace") = WorkspaceBox(), "Reason to reject this model, or None.")
      .def("benchmark", &benchmark, py::arg("calls") = 200000,
           "Mean µs per C++ call: position, full sample, closest point (local, global).")
      .def("__repr__", [](const PathModel& p) {
        return "PathModel(id=" + std::to_string(p.id()) + ", source='" + p.source() +
               "', path_length=" + std::to_string(p.pathLength()) + ", kernels=" +
               std::to_string(p.positionKernelCount()) + "/" + std::to_string(p.orientationKernelCount()) + ")";
      });
}

}  // namespace robdvt::bindings
