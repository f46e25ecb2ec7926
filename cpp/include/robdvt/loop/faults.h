// Fault flags reported in CONTROLLER_STATUS.fault_flags (bit set).
#pragma once

#include <cstdint>

namespace robdvt {

enum FaultFlag : std::int32_t {
  kFaultNone = 0,
  kFaultNonFiniteCommand = 1 << 0,  // a control law produced NaN/Inf: FAULT (safe hold)
  kFaultNonFiniteState = 1 << 1,    // the robot state was not finite: FAULT
};

}  // namespace robdvt
