#include <algorithm>
#include <utility>
#include <vector>

#include "binders.h"

namespace robdvt::bindings {
namespace {
std::vector<std::pair<int, Binder>>& binderRegistry() {
  static std::vector<std::pair<int, Binder>> registry;
  return registry;
}
}  // namespace

int registerBinder(int order, Binder binder) {
  binderRegistry().emplace_back(order, binder);
  return order;
}

}  // namespace robdvt::bindings

PYBIND11_MODULE(_core, module) {
  module.doc() = "robdvt C++ core: kinematics, phantom, simulated world, path model";
  auto& registry = robdvt::bindings::binderRegistry();
  std::stable_sort(registry.begin(), registry.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  for (const auto& [order, binder] : registry) binder(module);
}
