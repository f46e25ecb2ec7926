// Fault flags reported in CONTROLLER_STATUS.fault_flags (bit set).
#pragma once

#include <cstdint>

namespace robdvt {

enum FaultFlag : std::int32_t {
  kFaultNone = 0,
  kFaultNonFiniteCommand = 1 << 0,  // a control law produced NaN/Inf: FAULT (safe hold)
  kFaultNonFiniteState = 1 << 1,    // the robot state was not finite: FAULT
  kFaultForceLimit = 1 << 2,        // contact force above the ceiling: RETRACT
  kFaultWorkspace = 1 << 3,         // probe left the scanning workspace in a contact mode: FAULT
  kFaultWatchdog = 1 << 4,          // the exam workflow went silent during LAND/SWEEP: RETRACT
  kFaultNoPath = 1 << 5,            // LAND/SWEEP commanded without a valid path model: ignored
};

}  // namespace robdvt
