// Registry of the pybind11 binders that make up robdvt._core.
// Each cpp/bindings/bind_<area>.cpp registers one binder; module.cpp runs them in ascending order,
// so an area whose types others use (core math) registers with a lower order.
#pragma once

#include <pybind11/pybind11.h>

namespace robdvt::bindings {

using Binder = void (*)(pybind11::module_&);

int registerBinder(int order, Binder binder);

}  // namespace robdvt::bindings

#define ROBDVT_REGISTER_BINDER(order, function) \
  static const int robdvt_binder_registration_##function = ::robdvt::bindings::registerBinder(order, function)
