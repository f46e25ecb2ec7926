// robdvt._core: the phantom spec and the phantom's analytic geometry (robdvt/sim/phantom.h).
//   load_phantom_spec(path) -> dict, parse_phantom_spec(text, source="<string>") -> dict
//   PhantomSpecError: subclass of ValueError, message names the source file and the field.
//   Phantom(path=None) (None: the docs/design.md defaults), Phantom.from_file(path),
//   Phantom.from_yaml(text, source="<string>"):
//     surface_height(x, y), surface_gradient(x, y) -> (..., 2), surface_normal(x, y) -> (..., 3),
//     on_arm(x, y); x, y broadcast like numpy (m, B frame);
//     vein_center(t), vein_tangent(t), artery_center(t), arm_axis_point(t) -> (..., 3);
//     vein_depth(t), vein_lateral(t), vein_radius(t), vein_arc_length(t), thrombus_residual_open(t)
//     (the target vein); every vein k: vein_count, vein_ids, vein_index(id), vein_exists(k, t),
//     vein_center_of(k, t), vein_radius_of(k, t), vein_depth_of(k, t), collapse_force_of(k),
//     thrombus_at(k, t) -> dict; artery_radius_at(time); coupling_gap(x, y);
//     t_of_point(p), lateral_of_point(p) for p (..., 3); sticker_center(start) -> (3,);
//     oracle_path(n) -> (points n×3, axes n×3, s n); heightfield(cell=0.001) -> dict;
//     write_heightfield(path, cell=0.001) -> dict; spec (dict), to_yaml(), bumps (dict of arrays);
//     tissue: tissue_law (dict), elastic_force(indentation), tangent_stiffness(indentation),
//     indentation_at_force(force) (scale 1; arrays broadcast), stiffness_scale(x, y).
// Scalars in give Python floats (or (3,) arrays) out. Arrays cross through the buffer protocol and
// numpy's Python API, not pybind11/numpy.h (Debian's pybind11 2.10 breaks on NumPy 2).
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "binders.h"
#include "robdvt/sim/phantom.h"
#include "robdvt/sim/phantom_spec.h"
#include "robdvt/sim/tissue_contact.h"

namespace py = pybind11;
using namespace pybind11::literals;

namespace robdvt::bindings {
namespace {

py::module_ numpy() { return py::module_::import("numpy"); }

// A C-contiguous float64 view of any array-like, kept alive by `owner`.
struct DoubleArray {
  py::object owner;
  const double* data = nullptr;
  std::vector<py::ssize_t> shape;
  py::ssize_t size = 1;
};

DoubleArray asDoubles(const py::object& values) {
  DoubleArray array;
  array.owner = numpy().attr("asarray")(values, "dtype"_a = "float64", "order"_a = "C");  // keeps 0-d
  const py::buffer_info info = py::buffer(array.owner).request();
  array.data = static_cast<const double*>(info.ptr);
  array.shape = array.owner.attr("shape").cast<std::vector<py::ssize_t>>();
  array.size = info.size;
  return array;
}

std::pair<DoubleArray, DoubleArray> broadcastPair(const py::object& x, const py::object& y) {
  const py::tuple both = numpy().attr("broadcast_arrays")(numpy().attr("asarray")(x, "dtype"_a = "float64"),
                                                          numpy().attr("asarray")(y, "dtype"_a = "float64"));
  return {asDoubles(both[0]), asDoubles(both[1])};
}

// An uninitialised numpy array of `shape` (+ `trailing` if > 0) and its writable data pointer.
template <typename T>
std::pair<py::object, T*> emptyArray(std::vector<py::ssize_t> shape, py::ssize_t trailing, const char* dtype) {
  if (trailing > 0) shape.push_back(trailing);
  py::object array = numpy().attr("empty")(py::tuple(py::cast(shape)), "dtype"_a = dtype);
  T* data = static_cast<T*>(py::buffer(array).request(true).ptr);
  return {array, data};
}

// Scalar in → Python scalar out; array in → array of the same shape.
py::object finish(py::object array, bool scalar) { return scalar ? array.attr("item")() : array; }

template <typename F>
py::object mapXY(const py::object& x, const py::object& y, F f) {
  const auto [xs, ys] = broadcastPair(x, y);
  auto [out, data] = emptyArray<double>(xs.shape, 0, "float64");
  for (py::ssize_t i = 0; i < xs.size; ++i) data[i] = f(xs.data[i], ys.data[i]);
  return finish(out, xs.shape.empty());
}

template <int N, typename F>
py::object mapXYVector(const py::object& x, const py::object& y, F f) {
  const auto [xs, ys] = broadcastPair(x, y);
  auto [out, data] = emptyArray<double>(xs.shape, N, "float64");
  for (py::ssize_t i = 0; i < xs.size; ++i) {
    const Eigen::Matrix<double, N, 1> v = f(xs.data[i], ys.data[i]);
    for (int k = 0; k < N; ++k) data[N * i + k] = v[k];
  }
  return out;
}

template <typename F>
py::object mapT(const py::object& t, F f) {
  const DoubleArray ts = asDoubles(t);
  auto [out, data] = emptyArray<double>(ts.shape, 0, "float64");
  for (py::ssize_t i = 0; i < ts.size; ++i) data[i] = f(ts.data[i]);
  return finish(out, ts.shape.empty());
}

template <typename F>
py::object mapTVector(const py::object& t, F f) {
  const DoubleArray ts = asDoubles(t);
  auto [out, data] = emptyArray<double>(ts.shape, 3, "float64");
  for (py::ssize_t i = 0; i < ts.size; ++i) {
    const Eigen::Vector3d v = f(ts.data[i]);
    for (int k = 0; k < 3; ++k) data[3 * i + k] = v[k];
  }
  return out;
}

template <typename F>
py::object mapPoints(const py::object& points, F f) {
  const DoubleArray ps = asDoubles(points);
  if (ps.shape.empty() || ps.shape.back() != 3) throw py::value_error("points must have shape (..., 3)");
  std::vector<py::ssize_t> shape(ps.shape.begin(), ps.shape.end() - 1);
  auto [out, data] = emptyArray<double>(shape, 0, "float64");
  for (py::ssize_t i = 0; i < ps.size / 3; ++i) data[i] = f(Eigen::Vector3d(ps.data[3 * i], ps.data[3 * i + 1], ps.data[3 * i + 2]));
  return finish(out, shape.empty());
}

template <int N>
py::object vectorToNumpy(const Eigen::Matrix<double, N, 1>& v) {
  auto [out, data] = emptyArray<double>({}, N, "float64");
  for (int k = 0; k < N; ++k) data[k] = v[k];
  return out;
}

py::object pointsToNumpy(const std::vector<Eigen::Vector3d>& points) {
  auto [out, data] = emptyArray<double>({static_cast<py::ssize_t>(points.size())}, 3, "float64");
  for (std::size_t i = 0; i < points.size(); ++i) {
    for (int k = 0; k < 3; ++k) data[3 * i + k] = points[i][k];
  }
  return out;
}

py::object doublesToNumpy(const std::vector<double>& values) {
  auto [out, data] = emptyArray<double>({static_cast<py::ssize_t>(values.size())}, 0, "float64");
  std::copy(values.begin(), values.end(), data);
  return out;
}

template <std::size_t N>
py::list numberList(const std::array<double, N>& values) {
  return py::cast(std::vector<double>(values.begin(), values.end()));
}

py::dict sensorsToDict(const PhantomSensorsSpec& sensors) {
  const FtSensorNoise& ft = sensors.ft;
  const std::vector<double> initial_bias(ft.initial_bias.data(), ft.initial_bias.data() + 6);
  return py::dict(
      "noise_seed"_a = sensors.noise_seed, "depth_noise"_a = sensors.depth_noise,
      "ft"_a = py::dict("noise"_a = py::dict("force"_a = ft.force_noise, "torque"_a = ft.torque_noise),
                        "drift"_a = py::dict("force"_a = ft.force_drift, "torque"_a = ft.torque_drift),
                        "initial_bias"_a = py::cast(initial_bias), "bandwidth"_a = ft.bandwidth),
      "joint_torque"_a = py::dict("noise"_a = sensors.joint_torque.noise,
                                  "estimate_bandwidth"_a = sensors.joint_torque.estimate_bandwidth),
      "hand_eye_error"_a = py::dict("translation"_a = sensors.hand_eye_error.translation,
                                    "rotation_deg"_a = sensors.hand_eye_error.rotation_deg));
}

py::dict tissueToDict(const PhantomTissueSpec& tissue) {
  return py::dict("growth"_a = tissue.growth,
                  "relaxation"_a = py::dict("fraction"_a = tissue.relaxation.fraction,
                                            "time_constant"_a = tissue.relaxation.time_constant),
                  "variation"_a = py::dict("along"_a = tissue.variation.along, "around"_a = tissue.variation.around));
}

py::dict plantToDict(const PhantomPlantSpec& plant) {
  return py::dict("ideal"_a = plant.ideal,
                  "friction"_a = py::dict("coulomb"_a = numberList(plant.friction.coulomb),
                                          "velocity"_a = numberList(plant.friction.velocity),
                                          "offset"_a = numberList(plant.friction.offset),
                                          "viscous"_a = numberList(plant.friction.viscous)),
                  "rotor_inertia"_a = numberList(plant.rotor_inertia),
                  "payload_error"_a = py::dict("mass"_a = plant.payload_error.mass,
                                               "com"_a = numberList(plant.payload_error.com)));
}

py::dict veinToDict(const PhantomVeinSpec& vein, bool other) {
  py::dict out("id"_a = vein.id, "radius"_a = vein.radius, "depth"_a = py::cast(vein.depth),
               "lateral"_a = py::cast(vein.lateral), "collapse_force"_a = vein.collapse_force);
  if (other) {
    out["from"] = vein.from;
    out["to"] = vein.to;
    if (!vein.merge_into.empty()) {
      out["merge_into"] = vein.merge_into;
      out["merge_length"] = vein.merge_length;
    }
  }
  return out;
}

py::dict specToDict(const PhantomSpec& spec) {
  const PhantomArmSpec& arm = spec.arm;
  py::list thrombi;
  for (const PhantomThrombusSpec& thrombus : spec.thrombi) {
    py::dict item("from"_a = thrombus.from, "to"_a = thrombus.to, "residual_open"_a = thrombus.residual_open,
                  "compliance"_a = thrombus.compliance);
    if (!thrombus.vein.empty()) item["vein"] = thrombus.vein;
    thrombi.append(item);
  }
  py::list other_veins;
  for (const PhantomVeinSpec& vein : spec.other_veins) other_veins.append(veinToDict(vein, true));
  py::list coupling_loss;
  for (const PhantomCouplingLossSpec& patch : spec.coupling_loss) {
    coupling_loss.append(py::dict("from"_a = patch.from, "to"_a = patch.to, "lateral"_a = numberList(patch.lateral),
                                  "gap"_a = patch.gap));
  }
  const PhantomArterySpec& artery = spec.artery;
  return py::dict(
      "name"_a = spec.name, "seed"_a = spec.seed,
      "arm"_a = py::dict("origin"_a = py::cast(std::vector<double>(arm.origin.begin(), arm.origin.end())),
                         "yaw_deg"_a = arm.yaw_deg, "length"_a = arm.length,
                         "radius"_a = py::cast(std::vector<double>(arm.radius.begin(), arm.radius.end())),
                         "flatten"_a = arm.flatten,
                         "bumps"_a = py::dict("count"_a = arm.bumps.count, "amplitude"_a = arm.bumps.amplitude,
                                              "width"_a = arm.bumps.width),
                         "stiffness"_a = arm.stiffness, "damping"_a = arm.damping),
      "vein"_a = veinToDict(spec.vein, false), "other_veins"_a = other_veins,
      "artery"_a = py::dict("radius"_a = artery.radius, "lateral_from_vein"_a = artery.lateral_from_vein,
                            "depth_from_vein"_a = artery.depth_from_vein, "pulse"_a = artery.pulse,
                            "heart_rate_bpm"_a = artery.heart_rate_bpm, "collapse_force"_a = artery.collapse_force),
      "thrombi"_a = thrombi, "coupling_loss"_a = coupling_loss,
      "ultrasound"_a = py::dict("depth"_a = spec.ultrasound.depth, "gain_db"_a = spec.ultrasound.gain_db),
      "stickers"_a = py::dict("start"_a = spec.stickers.start, "end"_a = spec.stickers.end),
      "sensors"_a = sensorsToDict(spec.sensors), "tissue"_a = tissueToDict(spec.tissue),
      "plant"_a = plantToDict(spec.plant));
}

py::dict heightfieldToDict(const HeightfieldGrid& grid) {
  auto [data, values] = emptyArray<float>({grid.nrow, grid.ncol}, 0, "float32");
  std::memcpy(values, grid.data.data(), grid.data.size() * sizeof(float));
  return py::dict("center"_a = vectorToNumpy<2>(grid.center), "base_z"_a = grid.base_z,
                  "size"_a = doublesToNumpy(std::vector<double>(grid.size.begin(), grid.size.end())),
                  "nrow"_a = grid.nrow, "ncol"_a = grid.ncol, "cell_size"_a = grid.cell_size, "data"_a = data);
}

void checkVein(const Phantom& p, int k) {
  if (k < 0 || k >= p.veinCount()) {
    throw py::index_error("vein index " + std::to_string(k) + " out of range (the phantom has " +
                          std::to_string(p.veinCount()) + " veins)");
  }
}

}  // namespace

void bindPhantom(py::module_& m) {
  py::register_exception<PhantomSpecError>(m, "PhantomSpecError", PyExc_ValueError);
  m.attr("ULTRASOUND_DEPTH_PRESETS") =
      py::tuple(py::cast(std::vector<double>(kUltrasoundDepthPresets.begin(), kUltrasoundDepthPresets.end())));

  m.def("load_phantom_spec", [](const std::filesystem::path& path) { return specToDict(loadPhantomSpec(path.string())); },
        "path"_a, "Read and validate a phantom spec YAML file; every field filled in (defaults for missing ones).");
  m.def("parse_phantom_spec",
        [](const std::string& text, const std::string& source) { return specToDict(parsePhantomSpec(text, source)); },
        "text"_a, "source"_a = "<string>", "Parse and validate phantom spec YAML text.");

  py::class_<Phantom>(m, "Phantom",
                      "Analytic arm phantom (B frame, metres): skin surface, vein/artery, thrombi, stickers.")
      .def(py::init([](const std::optional<std::filesystem::path>& path) {
             return path ? Phantom::fromFile(path->string()) : Phantom(PhantomSpec{});
           }),
           "path"_a = py::none(), "Phantom from a spec file, or the docs/design.md default spec when path is None.")
      .def_static("from_file", [](const std::filesystem::path& path) { return Phantom::fromFile(path.string()); },
                  "path"_a)
      .def_static("from_yaml", &Phantom::fromYaml, "text"_a, "source"_a = "<string>")
      .def_property_readonly("spec", [](const Phantom& p) { return specToDict(p.spec()); })
      .def_property_readonly("name", [](const Phantom& p) { return p.spec().name; })
      .def("to_yaml", [](const Phantom& p) { return toYaml(p.spec()); })
      .def_property_readonly("table_height", &Phantom::tableHeight)
      .def_property_readonly("axis_direction", [](const Phantom& p) { return vectorToNumpy<3>(p.axisDirection()); })
      .def_property_readonly("lateral_direction", [](const Phantom& p) { return vectorToNumpy<3>(p.lateralDirection()); })
      .def_property_readonly("stiffness", &Phantom::stiffness)
      .def_property_readonly("damping", &Phantom::damping)
      .def_property_readonly("collapse_force", [](const Phantom& p) { return p.collapseForce(); })
      .def_property_readonly("tissue_law",
                             [](const Phantom& p) {
                               const TissueLaw law = tissueLaw(p.spec());
                               return py::dict("stiffness"_a = law.stiffness, "growth"_a = law.growth,
                                               "damping"_a = law.damping, "base_stiffness"_a = baseStiffness(law),
                                               "relaxation_fraction"_a = law.relaxation_fraction,
                                               "relaxation_time"_a = law.relaxation_time,
                                               "reference_force"_a = kStiffnessReferenceForce);
                             },
                             "The tissue's normal-force law (tissue_contact.h; linear and elastic when plant.ideal).")
      .def("elastic_force",
           [](const Phantom& p, const py::object& indentation) {
             const TissueLaw law = tissueLaw(p.spec());
             return mapT(indentation, [&law](double d) { return elasticForce(law, d); });
           },
           "indentation"_a, "Relaxed elastic force (N) at indentation (m), stiffness scale 1.")
      .def("tangent_stiffness",
           [](const Phantom& p, const py::object& indentation) {
             const TissueLaw law = tissueLaw(p.spec());
             return mapT(indentation, [&law](double d) { return tangentStiffness(law, d); });
           },
           "indentation"_a, "Tangent stiffness (N/m) of the relaxed tissue at indentation (m), scale 1.")
      .def("indentation_at_force",
           [](const Phantom& p, const py::object& force) {
             const TissueLaw law = tissueLaw(p.spec());
             return mapT(force, [&law](double f) { return indentationAtForce(law, f); });
           },
           "force"_a, "Indentation (m) at which the relaxed tissue pushes back with force (N), scale 1.")
      .def("stiffness_scale",
           [](const Phantom& p, const py::object& x, const py::object& y) {
             return mapXY(x, y, [&p](double a, double b) { return p.stiffnessScale(a, b); });
           },
           "x"_a, "y"_a, "Local tissue stiffness scale under plan points (x, y) in B, m.")
      .def_property_readonly("vein_length", &Phantom::veinLength)
      .def("surface_height",
           [](const Phantom& p, const py::object& x, const py::object& y) {
             return mapXY(x, y, [&p](double a, double b) { return p.surfaceHeight(a, b); });
           },
           "x"_a, "y"_a)
      .def("surface_gradient",
           [](const Phantom& p, const py::object& x, const py::object& y) {
             return mapXYVector<2>(x, y, [&p](double a, double b) { return p.surfaceGradient(a, b); });
           },
           "x"_a, "y"_a)
      .def("surface_normal",
           [](const Phantom& p, const py::object& x, const py::object& y) {
             return mapXYVector<3>(x, y, [&p](double a, double b) { return p.surfaceNormal(a, b); });
           },
           "x"_a, "y"_a)
      .def("on_arm",
           [](const Phantom& p, const py::object& x, const py::object& y) {
             py::object values = mapXY(x, y, [&p](double a, double b) { return p.onArm(a, b) ? 1.0 : 0.0; });
             return py::isinstance<py::float_>(values) ? py::object(py::bool_(values.cast<double>() > 0.5))
                                                       : values.attr("astype")("bool");
           },
           "x"_a, "y"_a)
      .def("arm_radius", [](const Phantom& p, const py::object& t) { return mapT(t, [&p](double v) { return p.armRadius(v); }); },
           "t"_a)
      .def("arm_axis_point",
           [](const Phantom& p, const py::object& t) { return mapTVector(t, [&p](double v) { return p.armAxisPoint(v); }); },
           "t"_a)
      .def("t_of_point",
           [](const Phantom& p, const py::object& points) {
             return mapPoints(points, [&p](const Eigen::Vector3d& q) { return p.tOfPoint(q); });
           },
           "p"_a)
      .def("lateral_of_point",
           [](const Phantom& p, const py::object& points) {
             return mapPoints(points, [&p](const Eigen::Vector3d& q) { return p.lateralOfPoint(q); });
           },
           "p"_a)
      .def("vein_center",
           [](const Phantom& p, const py::object& t) { return mapTVector(t, [&p](double v) { return p.veinCenter(v); }); },
           "t"_a)
      .def("vein_tangent",
           [](const Phantom& p, const py::object& t) { return mapTVector(t, [&p](double v) { return p.veinTangent(v); }); },
           "t"_a)
      .def("vein_depth", [](const Phantom& p, const py::object& t) { return mapT(t, [&p](double v) { return p.veinDepth(v); }); },
           "t"_a)
      .def("vein_lateral",
           [](const Phantom& p, const py::object& t) { return mapT(t, [&p](double v) { return p.veinLateral(v); }); }, "t"_a)
      .def("vein_radius", [](const Phantom& p, const py::object& t) { return mapT(t, [&p](double v) { return p.veinRadius(v); }); },
           "t"_a)
      .def("vein_arc_length",
           [](const Phantom& p, const py::object& t) { return mapT(t, [&p](double v) { return p.veinArcLength(v); }); },
           "t"_a)
      .def("artery_center",
           [](const Phantom& p, const py::object& t) { return mapTVector(t, [&p](double v) { return p.arteryCenter(v); }); },
           "t"_a)
      .def("artery_radius", &Phantom::arteryRadius)
      .def("artery_radius_at",
           [](const Phantom& p, const py::object& time) { return mapT(time, [&p](double v) { return p.arteryRadiusAt(v); }); },
           "time"_a, "The artery's radius (m) at time (s): its pulse.")
      .def_property_readonly("vein_count", &Phantom::veinCount)
      .def_property_readonly("vein_ids",
                             [](const Phantom& p) {
                               std::vector<std::string> ids;
                               for (int k = 0; k < p.veinCount(); ++k) ids.push_back(p.veinSpec(k).id);
                               return ids;
                             },
                             "Vein ids by index: the target vein first, then other_veins.")
      .def("vein_index", &Phantom::veinIndex, "id"_a, "Index of the vein with that id (−1: none).")
      .def("vein_exists",
           [](const Phantom& p, int k, const py::object& t) {
             checkVein(p, k);
             py::object values = mapT(t, [&p, k](double v) { return p.veinExists(k, v) ? 1.0 : 0.0; });
             return py::isinstance<py::float_>(values) ? py::object(py::bool_(values.cast<double>() > 0.5))
                                                       : values.attr("astype")("bool");
           },
           "k"_a, "t"_a)
      .def("vein_center_of",
           [](const Phantom& p, int k, const py::object& t) {
             checkVein(p, k);
             return mapTVector(t, [&p, k](double v) { return p.veinCenter(k, v); });
           },
           "k"_a, "t"_a, "Centre (B, m) of vein k at fractions t.")
      .def("vein_radius_of",
           [](const Phantom& p, int k, const py::object& t) {
             checkVein(p, k);
             return mapT(t, [&p, k](double v) { return p.veinRadius(k, v); });
           },
           "k"_a, "t"_a)
      .def("vein_depth_of",
           [](const Phantom& p, int k, const py::object& t) {
             checkVein(p, k);
             return mapT(t, [&p, k](double v) { return p.veinDepth(k, v); });
           },
           "k"_a, "t"_a)
      .def("collapse_force_of", [](const Phantom& p, int k) { checkVein(p, k); return p.collapseForce(k); }, "k"_a)
      .def("thrombus_at",
           [](const Phantom& p, int k, double t) {
             checkVein(p, k);
             const Phantom::Thrombus thrombus = p.thrombusAt(k, t);
             return py::dict("present"_a = thrombus.present, "residual_open"_a = thrombus.residual_open,
                             "compliance"_a = thrombus.compliance, "least_open"_a = thrombus.leastOpen());
           },
           "k"_a, "t"_a, "Thrombus of vein k at fraction t: present, residual_open, compliance, least_open.")
      .def("coupling_gap",
           [](const Phantom& p, const py::object& x, const py::object& y) {
             return mapXY(x, y, [&p](double a, double b) { return p.couplingGap(a, b); });
           },
           "x"_a, "y"_a, "Air gap (m) the face must press out at plan points (x, y); negative where there is gel.")
      .def("thrombus_residual_open",
           [](const Phantom& p, const py::object& t) {
             return mapT(t, [&p](double v) { return p.thrombusResidualOpen(v); });
           },
           "t"_a)
      .def("sticker_center", [](const Phantom& p, bool start) { return vectorToNumpy<3>(p.stickerCenter(start)); },
           "start"_a)
      .def("sticker_t", &Phantom::stickerT, "start"_a)
      .def("sticker_radius", &Phantom::stickerRadius)
      .def_property_readonly("bumps",
                             [](const Phantom& p) {
                               std::vector<double> x, y, amplitude, sigma;
                               for (const PhantomBump& bump : p.bumps()) {
                                 x.push_back(bump.center.x());
                                 y.push_back(bump.center.y());
                                 amplitude.push_back(bump.amplitude);
                                 sigma.push_back(bump.sigma);
                               }
                               return py::dict("x"_a = doublesToNumpy(x), "y"_a = doublesToNumpy(y),
                                               "amplitude"_a = doublesToNumpy(amplitude), "sigma"_a = doublesToNumpy(sigma));
                             })
      .def("oracle_path",
           [](const Phantom& p, int n) {
             const OraclePath path = p.oraclePath(n);
             return py::make_tuple(pointsToNumpy(path.points), pointsToNumpy(path.axes), doublesToNumpy(path.s));
           },
           "n"_a,
           "Skin points above the vein centre between the stickers: (points n×3, probe axes n×3 into the skin, "
           "normalised arc length s).")
      .def("heightfield", [](const Phantom& p, double cell) { return heightfieldToDict(p.heightfield(cell)); },
           "cell"_a = 0.001,
           "MuJoCo hfield: center (x, y), base_z, size (4), nrow, ncol, cell_size, data nrow×ncol float32 in [0, 1] "
           "(row r at y = center.y - size[1] + r*cell, column c at x = center.x - size[0] + c*cell).")
      .def("write_heightfield",
           [](const Phantom& p, const std::filesystem::path& path, double cell) {
             const HeightfieldGrid grid = p.heightfield(cell);
             writeHeightfieldFile(grid, path.string());
             return heightfieldToDict(grid);
           },
           "path"_a, "cell"_a = 0.001, "Write a MuJoCo custom binary hfield file and return the grid dict.");
}

}  // namespace robdvt::bindings
