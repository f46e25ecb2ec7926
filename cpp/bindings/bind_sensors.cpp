// robdvt._core: the simulated sensors (ultrasound B-mode, RGBD camera) for Python tools, tests
// and dataset generation. Same code as the controller's sensor thread.
//   UltrasoundGeometry(width=256, height=256, footprint=0.0375, depth=0.055): the probe's ^P_I T
//     (robot/ultrasound_geometry.h): .col_spacing, .row_spacing, .pixel_area (m, m²),
//     .pixel_to_probe(rows, cols) / .pixel_to_base(position, quaternion, rows, cols) -> N×3,
//     .image_to_probe() -> 4×4, .to_dict(), UltrasoundGeometry.from_dict(d)
//   UltrasoundParams(): every appearance and tissue parameter as an attribute
//     (ultrasound_simulator.h), .to_dict(), UltrasoundParams.from_dict(d) (unknown fields: error)
//   UltrasoundSimulator(phantom, geometry=None (the phantom's presets), params=UltrasoundParams())
//     .simulate(position, quaternion, twist=None, time=0.0, phantom_pose=None) -> dict (image,
//     mask, labels, collapsed_walls, column_coupled, contact, ground truth of every vein and the
//     artery); phantom_pose (position, quaternion w, x, y, z): the patient's T_B_A (moved phantom)
//     .place_on_oracle_path(s, force, lateral=0.0) -> (position, quaternion w, x, y, z)
//     .place_probe(skin_point, axis, scan_direction, force) -> (position, quaternion)
//     .geometry, .params
//   RgbdCamera(phantom, width=640, height=480, shadows=False)
//     .capture(q, phantom_pose=None) -> dict (rgb, depth, intrinsics, T_B_C calibrated and true)
//   camera_survey_configuration(phantom, urdf_path, height=0.42) -> q (rad)
// Images are numpy arrays, row 0 first; positions m in B; quaternions w, x, y, z. The contact
// state of a pose comes from the same TissueContact spring model as the simulated world's.
// Simulation and rendering release the GIL; one call at a time per object.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstring>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "binders.h"
#include "robdvt/sim/rgbd_camera.h"
#include "robdvt/sim/tissue_contact.h"
#include "robdvt/sim/ultrasound_simulator.h"

namespace py = pybind11;
using namespace pybind11::literals;

namespace robdvt::bindings {
namespace {

struct ParamField {
  const char* name;
  double UltrasoundParams::*member;
};

constexpr ParamField kParamFields[] = {
    {"skin_thickness", &UltrasoundParams::skin_thickness},
    {"fat_thickness", &UltrasoundParams::fat_thickness},
    {"fat_variation", &UltrasoundParams::fat_variation},
    {"fascia_thickness", &UltrasoundParams::fascia_thickness},
    {"bone_height_ratio", &UltrasoundParams::bone_height_ratio},
    {"bone_radius_ratio", &UltrasoundParams::bone_radius_ratio},
    {"echo_skin", &UltrasoundParams::echo_skin},
    {"echo_fat", &UltrasoundParams::echo_fat},
    {"echo_septa", &UltrasoundParams::echo_septa},
    {"echo_muscle", &UltrasoundParams::echo_muscle},
    {"echo_muscle_fibres", &UltrasoundParams::echo_muscle_fibres},
    {"echo_fascia", &UltrasoundParams::echo_fascia},
    {"echo_blood", &UltrasoundParams::echo_blood},
    {"echo_clot", &UltrasoundParams::echo_clot},
    {"echo_wall", &UltrasoundParams::echo_wall},
    {"echo_bone", &UltrasoundParams::echo_bone},
    {"echo_table", &UltrasoundParams::echo_table},
    {"attenuation_gel", &UltrasoundParams::attenuation_gel},
    {"attenuation_skin", &UltrasoundParams::attenuation_skin},
    {"attenuation_fat", &UltrasoundParams::attenuation_fat},
    {"attenuation_muscle", &UltrasoundParams::attenuation_muscle},
    {"attenuation_blood", &UltrasoundParams::attenuation_blood},
    {"attenuation_clot", &UltrasoundParams::attenuation_clot},
    {"attenuation_bone", &UltrasoundParams::attenuation_bone},
    {"tgc_db_per_m", &UltrasoundParams::tgc_db_per_m},
    {"gain_db", &UltrasoundParams::gain_db},
    {"dynamic_range_db", &UltrasoundParams::dynamic_range_db},
    {"speckle", &UltrasoundParams::speckle},
    {"psf_axial_sigma", &UltrasoundParams::psf_axial_sigma},
    {"psf_lateral_sigma", &UltrasoundParams::psf_lateral_sigma},
    {"psf_lateral_growth", &UltrasoundParams::psf_lateral_growth},
    {"focus_depth", &UltrasoundParams::focus_depth},
    {"scatterer_cell", &UltrasoundParams::scatterer_cell},
    {"scatterer_cell_elevation", &UltrasoundParams::scatterer_cell_elevation},
};

py::dict paramsToDict(const UltrasoundParams& params) {
  py::dict out;
  for (const ParamField& field : kParamFields) out[field.name] = params.*(field.member);
  out["seed"] = params.seed;
  return out;
}

UltrasoundParams paramsFromDict(const py::dict& values) {
  UltrasoundParams params;
  for (const auto& [key_object, value] : values) {
    const std::string key = py::cast<std::string>(key_object);
    if (key == "seed") {
      params.seed = py::cast<std::uint64_t>(value);
      continue;
    }
    bool known = false;
    for (const ParamField& field : kParamFields) {
      if (key == field.name) {
        if (!py::isinstance<py::float_>(value) && !py::isinstance<py::int_>(value)) {
          throw py::value_error("ultrasound params: field '" + key + "' must be a number");
        }
        params.*(field.member) = py::cast<double>(value);
        known = true;
        break;
      }
    }
    if (!known) throw py::value_error("ultrasound params: unknown field '" + key + "'");
  }
  return params;
}

UltrasoundGeometry geometryFromDict(const py::dict& values) {
  UltrasoundGeometry g;
  for (const auto& [key_object, value] : values) {
    const std::string key = py::cast<std::string>(key_object);
    if (key == "width") {
      g.width = py::cast<int>(value);
    } else if (key == "height") {
      g.height = py::cast<int>(value);
    } else if (key == "footprint") {
      g.footprint = py::cast<double>(value);
    } else if (key == "depth") {
      g.depth = py::cast<double>(value);
    } else {
      throw py::value_error("ultrasound geometry: unknown field '" + key +
                            "' (expected width, height, footprint, depth)");
    }
  }
  if (!(g.width > 0 && g.height > 0 && g.footprint > 0.0 && g.depth > 0.0)) {
    throw py::value_error("ultrasound geometry: width, height, footprint, depth must be positive");
  }
  return g;
}

Pose poseFrom(const Eigen::Vector3d& position, const Eigen::Vector4d& wxyz) {
  const Eigen::Quaterniond q(wxyz[0], wxyz[1], wxyz[2], wxyz[3]);
  if (std::abs(q.norm() - 1.0) > 1e-3) {
    throw py::value_error("quaternion (w, x, y, z) must have unit norm, has " + std::to_string(q.norm()));
  }
  Pose pose;
  pose.position = position;
  pose.orientation = q.normalized();
  return pose;
}

py::tuple poseTuple(const Pose& pose) {
  const Eigen::Quaterniond& q = pose.orientation;
  return py::make_tuple(Eigen::Vector3d(pose.position), Eigen::Vector4d(q.w(), q.x(), q.y(), q.z()));
}

py::array_t<std::uint8_t> imageArray(const std::vector<std::uint8_t>& data, int height, int width) {
  py::array_t<std::uint8_t> out({height, width});
  std::memcpy(out.mutable_data(), data.data(), data.size());
  return out;
}

py::dict vesselDict(const VesselTruth& v) {
  return py::dict("present"_a = v.present, "visible"_a = v.visible, "t"_a = v.t,
                  "center_b"_a = Eigen::Vector3d(v.center_B), "center_px"_a = Eigen::Vector2d(v.center_px),
                  "rest_center_b"_a = Eigen::Vector3d(v.rest_center_B), "rest_radius"_a = v.rest_radius,
                  "collapse"_a = v.collapse, "pressure_ratio"_a = v.pressure_ratio,
                  "thrombosed"_a = v.thrombosed, "residual_open"_a = v.residual_open,
                  "compliance"_a = v.compliance, "least_open"_a = v.least_open, "coupled"_a = v.coupled,
                  "area"_a = v.area, "rest_area"_a = v.rest_area);
}

class PyUltrasound {
 public:
  PyUltrasound(const Phantom& phantom, const UltrasoundGeometry& geometry,
               const UltrasoundParams& params)
      : phantom_(std::make_unique<Phantom>(phantom)),
        tissue_(std::make_unique<TissueContact>(*phantom_, probeContactParams(*phantom_))) {
    simulator_ = std::make_unique<UltrasoundSimulator>(*phantom_, *tissue_, geometry, params);
  }

  py::dict simulate(const Eigen::Vector3d& position, const Eigen::Vector4d& wxyz,
                    const std::optional<Vector6d>& twist, double time,
                    const std::optional<std::pair<Eigen::Vector3d, Eigen::Vector4d>>& phantom_pose) {
    const Pose pose = poseFrom(position, wxyz);
    const PhantomPose phantom{phantom_pose ? poseFrom(phantom_pose->first, phantom_pose->second) : Pose{},
                              Vector6d::Zero()};
    {
      py::gil_scoped_release release;
      tissue_->compute(pose.position, pose.orientation.toRotationMatrix(),
                       twist.value_or(Vector6d::Zero()), phantom, contact_);
      simulator_->simulate(pose, phantom.T_B_A, contact_, frame_, time);
    }
    return frameDict();
  }

  py::tuple placeOnOraclePath(double s, double force, double lateral) {
    return poseTuple(placeProbeOnOraclePath(*phantom_, *tissue_, s, force, lateral, contact_));
  }

  py::tuple place(const Eigen::Vector3d& skin_point, const Eigen::Vector3d& axis,
                  const Eigen::Vector3d& scan_direction, double force) {
    return poseTuple(placeProbe(*tissue_, skin_point, axis, scan_direction, force, contact_));
  }

  const UltrasoundGeometry& geometry() const { return simulator_->geometry(); }
  const UltrasoundParams& params() const { return simulator_->params(); }

 private:
  py::dict frameDict() const {
    const UltrasoundFrame& f = frame_;
    py::dict contact("in_contact"_a = contact_.in_contact, "normal_force"_a = contact_.normal_force,
                     "indentation"_a = contact_.indentation);
    py::list veins;
    for (std::size_t k = 0; k < f.veins.size(); ++k) {
      py::dict vein = vesselDict(f.veins[k]);
      vein["id"] = phantom_->veinSpec(static_cast<int>(k)).id;
      vein["pixels"] = f.vein_pixels[k];
      veins.append(vein);
    }
    py::array_t<std::uint8_t> coupled(f.width);
    std::memcpy(coupled.mutable_data(), f.column_coupled.data(), f.column_coupled.size());
    return py::dict("image"_a = imageArray(f.image, f.height, f.width),
                    "mask"_a = imageArray(f.mask, f.height, f.width),
                    "labels"_a = imageArray(f.labels, f.height, f.width),
                    "collapsed_walls"_a = imageArray(f.collapsed_walls, f.height, f.width),
                    "column_coupled"_a = coupled, "coupled_fraction"_a = f.coupled_fraction,
                    "time"_a = f.time, "in_contact"_a = f.in_contact,
                    "contact_force"_a = f.contact_force, "contact"_a = contact,
                    "veins"_a = veins, "vein"_a = vesselDict(f.vein), "artery"_a = vesselDict(f.artery),
                    "mask_pixels"_a = f.mask_pixels, "mask_area"_a = f.maskArea(simulator_->geometry()),
                    "mask_centroid_px"_a = Eigen::Vector2d(f.mask_centroid_px),
                    "mask_centroid_b"_a = Eigen::Vector3d(f.mask_centroid_B));
  }

  std::unique_ptr<Phantom> phantom_;
  std::unique_ptr<TissueContact> tissue_;
  std::unique_ptr<UltrasoundSimulator> simulator_;
  TissueContactState contact_;
  UltrasoundFrame frame_;
};

Eigen::Matrix4d matrixOf(const Eigen::Isometry3d& T) { return T.matrix(); }

py::dict intrinsicsDict(const Intrinsics& k) {
  return py::dict("width"_a = k.width, "height"_a = k.height, "fx"_a = k.fx, "fy"_a = k.fy,
                  "cx"_a = k.cx, "cy"_a = k.cy);
}

class PyRgbdCamera {
 public:
  PyRgbdCamera(const Phantom& phantom, int width, int height, bool shadows) {
    RgbdCameraOptions options;
    options.width = width;
    options.height = height;
    options.shadows = shadows;
    camera_ = std::make_unique<RgbdCamera>(phantom, options);
  }

  py::dict capture(const Vector7d& q,
                   const std::optional<std::pair<Eigen::Vector3d, Eigen::Vector4d>>& phantom_pose) {
    const Pose T_B_A = phantom_pose ? poseFrom(phantom_pose->first, phantom_pose->second) : Pose{};
    {
      py::gil_scoped_release release;
      camera_->capture(q, T_B_A, frame_);
    }
    const int h = frame_.rgb.height, w = frame_.rgb.width;
    py::array_t<std::uint8_t> rgb({h, w, 3});
    std::memcpy(rgb.mutable_data(), frame_.rgb.data.data(), frame_.rgb.data.size());
    py::array_t<std::uint16_t> raw({h, w});
    std::memcpy(raw.mutable_data(), frame_.depth.data(), frame_.depth.size() * sizeof(std::uint16_t));
    py::array_t<float> depth({h, w});
    float* out = depth.mutable_data();
    for (std::size_t i = 0; i < frame_.depth.size(); ++i) {
      out[i] = static_cast<float>(frame_.depth[i] * RgbdCamera::kDepthUnit);
    }
    return py::dict("rgb"_a = rgb, "depth"_a = depth, "depth_raw"_a = raw,
                    "depth_unit"_a = RgbdCamera::kDepthUnit, "intrinsics"_a = intrinsicsDict(frame_.intrinsics),
                    "T_B_C"_a = matrixOf(frame_.T_B_C_calibrated), "T_B_C_true"_a = matrixOf(frame_.T_B_C_true),
                    "index"_a = frame_.index);
  }

  py::dict intrinsics() const { return intrinsicsDict(camera_->intrinsics()); }
  Eigen::Matrix4d calibrationError() const { return camera_->calibrationError().matrix(); }
  double depthNoise() const { return camera_->depthNoise(); }

 private:
  std::unique_ptr<RgbdCamera> camera_;
  RgbdFrame frame_;
};

}  // namespace

void bindSensors(py::module_& module) {
  py::class_<UltrasoundGeometry>(module, "UltrasoundGeometry",
                                 "The probe's image calibration, the paper's ^P_I T: pixel (row, col) "
                                 "is x_P = 0, y_P = footprint/width·col − footprint/2, "
                                 "z_P = depth/height·row (m).")
      .def(py::init([](int width, int height, double footprint, double depth) {
             py::dict d("width"_a = width, "height"_a = height, "footprint"_a = footprint,
                        "depth"_a = depth);
             return geometryFromDict(d);
           }),
           "width"_a = 256, "height"_a = 256, "footprint"_a = 0.0375, "depth"_a = 0.055)
      .def_readonly("width", &UltrasoundGeometry::width, "W, columns along y_P")
      .def_readonly("height", &UltrasoundGeometry::height, "H, rows along z_P")
      .def_readonly("footprint", &UltrasoundGeometry::footprint, "L_p, m")
      .def_readonly("depth", &UltrasoundGeometry::depth, "D_img, m")
      .def_property_readonly("col_spacing", &UltrasoundGeometry::colSpacing, "m per column")
      .def_property_readonly("row_spacing", &UltrasoundGeometry::rowSpacing, "m per row")
      .def_property_readonly("pixel_area", &UltrasoundGeometry::pixelArea, "m² per pixel")
      .def(
          "pixel_to_probe",
          [](const UltrasoundGeometry& g, const Eigen::VectorXd& rows, const Eigen::VectorXd& cols) {
            if (rows.size() != cols.size()) throw py::value_error("pixel_to_probe: rows and cols differ in length");
            Eigen::MatrixXd out(rows.size(), 3);
            for (Eigen::Index i = 0; i < rows.size(); ++i) out.row(i) = g.pixelToProbe(rows[i], cols[i]).transpose();
            return out;
          },
          "rows"_a, "cols"_a, "^P_I T of pixels: N×3 points in P, m.")
      .def(
          "pixel_to_base",
          [](const UltrasoundGeometry& g, const Eigen::Vector3d& position, const Eigen::Vector4d& wxyz,
             const Eigen::VectorXd& rows, const Eigen::VectorXd& cols) {
            if (rows.size() != cols.size()) throw py::value_error("pixel_to_base: rows and cols differ in length");
            const Pose pose = poseFrom(position, wxyz);
            Eigen::MatrixXd out(rows.size(), 3);
            for (Eigen::Index i = 0; i < rows.size(); ++i) out.row(i) = g.pixelToBase(pose, rows[i], cols[i]).transpose();
            return out;
          },
          "position"_a, "quaternion"_a, "rows"_a, "cols"_a,
          "^B_I T of pixels for probe pose T_B_P (position m, quaternion w, x, y, z): N×3 in B, m.")
      .def("image_to_probe", &UltrasoundGeometry::imageToProbe, "The paper's 4×4 ^P_I T.")
      .def("to_dict", [](const UltrasoundGeometry& g) {
        return py::dict("width"_a = g.width, "height"_a = g.height, "footprint"_a = g.footprint,
                        "depth"_a = g.depth);
      })
      .def_static("from_dict", &geometryFromDict, "values"_a,
                  "From width, height, footprint, depth (JSON records); unknown fields are errors.")
      .def("__eq__", [](const UltrasoundGeometry& a, const UltrasoundGeometry& b) {
        return a.width == b.width && a.height == b.height && a.footprint == b.footprint && a.depth == b.depth;
      })
      .def("__repr__", [](const UltrasoundGeometry& g) {
        return "UltrasoundGeometry(width=" + std::to_string(g.width) + ", height=" + std::to_string(g.height) +
               ", footprint=" + std::to_string(g.footprint) + ", depth=" + std::to_string(g.depth) + ")";
      });

  auto params = py::class_<UltrasoundParams>(
      module, "UltrasoundParams",
      "Appearance and tissue parameters of the B-mode simulator (ultrasound_simulator.h states "
      "units and the ranges --randomize draws from).");
  params.def(py::init<>())
      .def_readwrite("seed", &UltrasoundParams::seed)
      .def("to_dict", &paramsToDict)
      .def_static("from_dict", &paramsFromDict, "values"_a,
                  "From a dict of fields (dataset records); unknown fields are errors.")
      .def_static("field_names", [] {
        std::vector<std::string> names;
        for (const ParamField& field : kParamFields) names.emplace_back(field.name);
        return names;
      });
  for (const ParamField& field : kParamFields) {
    const auto member = field.member;
    params.def_property(
        field.name, [member](const UltrasoundParams& p) { return p.*member; },
        [member](UltrasoundParams& p, double value) { p.*member = value; });
  }

  py::class_<PyUltrasound>(module, "UltrasoundSimulator",
                           "Simulated B-mode of a phantom (copy kept): image geometry per the "
                           "paper's ^P_I T, contact from the world's spring model.")
      .def(py::init([](const Phantom& phantom, const std::optional<UltrasoundGeometry>& geometry,
                       const UltrasoundParams& params) {
             return PyUltrasound(phantom, geometry.value_or(ultrasoundGeometry(phantom.spec())), params);
           }),
           "phantom"_a, "geometry"_a = py::none(), "params"_a = UltrasoundParams{},
           "geometry None: the phantom's scanner presets (ultrasound.depth).")
      .def("simulate", &PyUltrasound::simulate, "position"_a, "quaternion"_a, "twist"_a = py::none(),
           "time"_a = 0.0, "phantom_pose"_a = py::none(),
           "Frame for probe pose T_B_P (position m, quaternion w, x, y, z) moving with `twist` "
           "(linear m/s, angular rad/s in B; default at rest) at time `time` (s, the artery's "
           "pulse). Returns image, mask (any vein), labels (0, vein k + 1, 255 artery), "
           "collapsed_walls (H×W uint8), column_coupled (W), contact, and ground truth of every "
           "vein (veins, vein = the target's) and of the artery. phantom_pose (position, "
           "quaternion): the patient's pose T_B_A (default: still); positions stay in B.")
      .def("place_on_oracle_path", &PyUltrasound::placeOnOraclePath, "s"_a, "force"_a,
           "lateral"_a = 0.0,
           "Quasi-static probe pose over the oracle path at s with contact force `force` N, "
           "shifted `lateral` m along y_P: (position, quaternion w, x, y, z).")
      .def("place_probe", &PyUltrasound::place, "skin_point"_a, "axis"_a, "scan_direction"_a,
           "force"_a, "Probe pose at a skin point with z_P = axis, pushed to `force` N.")
      .def_property_readonly("geometry", &PyUltrasound::geometry)
      .def_property_readonly("params", &PyUltrasound::params);

  py::class_<PyRgbdCamera>(module, "RgbdCamera",
                           "Simulated eye-in-hand RGBD camera on its own render model of the "
                           "phantom's scene: rendered RGB, noisy 1 mm depth, T_B_C.")
      .def(py::init<const Phantom&, int, int, bool>(), "phantom"_a, "width"_a = 640, "height"_a = 480,
           "shadows"_a = false)
      .def("capture", &PyRgbdCamera::capture, "q"_a, "phantom_pose"_a = py::none(),
           "Puts the robot at q (rad) and captures: rgb (H×W×3 uint8), depth (H×W float32 m, 0 = "
           "no return), depth_raw (uint16 units of depth_unit m), intrinsics, T_B_C (4×4, as "
           "calibrated: what the pipeline gets), T_B_C_true (4×4, ground truth), index; "
           "phantom_pose (position, quaternion w, x, y, z): the patient's T_B_A (default: still).")
      .def_property_readonly("intrinsics", &PyRgbdCamera::intrinsics)
      .def_property_readonly("calibration_error", &PyRgbdCamera::calibrationError,
                             "ΔT = T_{C_true C_cal} (4×4): T_B_C = T_B_C_true · ΔT.")
      .def_property_readonly("depth_noise", &PyRgbdCamera::depthNoise, "m, 1σ");

  module.def(
      "camera_survey_configuration",
      [](const Phantom& phantom, const std::string& urdf_path, double height) {
        KdlModel model(urdf_path);
        return cameraSurveyConfiguration(phantom, model, height);
      },
      "phantom"_a, "urdf_path"_a, "height"_a = 0.42,
      "Joint positions (rad) putting the wrist camera `height` m above the middle of the arm, "
      "looking straight down with image x along the arm.");
}

}  // namespace robdvt::bindings
