// robdvt._core: the C++ core for Python, assembled from its parts in dependency order.
#include "binders.h"

PYBIND11_MODULE(_core, module) {
  module.doc() = "robdvt C++ core: kinematics, phantom, simulated world and sensors, path model, "
                 "controller facts";
  using namespace robdvt::bindings;
  bindKinematics(module);
  bindPhantom(module);
  bindMotion(module);
  bindRender(module);
  bindPath(module);
  bindController(module);
  bindMessageAuth(module);
  bindWorld(module);
  bindSensors(module);
}
