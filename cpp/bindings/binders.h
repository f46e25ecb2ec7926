// The parts of robdvt._core, one binding file each (cpp/bindings/bind_<area>.cpp). module.cpp
// calls them in this order: an area whose types others use comes first.
#pragma once

#include <pybind11/pybind11.h>

namespace robdvt::bindings {

void bindKinematics(pybind11::module_& m);  // KdlModel, Panda limits
void bindPhantom(pybind11::module_& m);     // PhantomSpec, Phantom, tissue law
void bindMotion(pybind11::module_& m);      // MotionScenario, PatientMotion (the patient's pose)
void bindRender(pybind11::module_& m);      // OffscreenRenderer
void bindPath(pybind11::module_& m);        // PathModel, fit helpers, validation, LCM/JSON coding
void bindController(pybind11::module_& m);  // faults, modes, limits, reachability, channels
void bindMessageAuth(pybind11::module_& m); // MessageAuthenticator (the commands' MAC check)
void bindWorld(pybind11::module_& m);       // World (MuJoCo scene) for tools
void bindSensors(pybind11::module_& m);     // UltrasoundGeometry/Params/Simulator, RgbdCamera

}  // namespace robdvt::bindings
