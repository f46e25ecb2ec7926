// What the exam workflow asks of the controller, after validation by the LCM bridge.
// Plain fixed-size data so it can cross the lock-free mailbox into the tick.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "robdvt/control/force_law.h"
#include "robdvt/core/pose_math.h"

namespace robdvt {

// kTare: hold still in free space while the payload-compensated F/T wrench is averaged; the
// mean becomes the offset subtracted from every later reading (TareMode).
enum class ExamMode : std::int8_t { kHold, kMove, kLand, kSweep, kInteract, kRetract, kFault, kTare };

const char* examModeName(ExamMode mode);
std::optional<ExamMode> parseExamMode(const std::string& name);

struct ExamCommand {
  std::int64_t owner_id = 0;   // the commander (non-zero), see CommandArbiter
  std::int64_t command_id = 0; // strictly increasing per owner
  bool heartbeat = false;      // only keeps the owner alive: no command fields
  bool takeover = false;       // a HOLD or RETRACT that takes the controller from a live owner
  std::int64_t utime = 0;      // sender's time, µs
  ExamMode mode = ExamMode::kHold;
  Pose target;                 // MOVE: probe pose in B
  double max_speed = 0.0;      // MOVE: m/s, 0 = configured default
  double f_d = 0.0;            // N (INTERACT: the fixture's starting f_d)
  double v_s = 0.0;            // m/s
  double s_start = 0.0;        // LAND, SWEEP, INTERACT (where it lands when not in contact)
  double s_end = 1.0;
  bool detent = false;         // INTERACT: a detent at s_start (VirtualFixture::setDetent)
  bool sets_controller = false;  // false keeps the active force controller
  ForceControllerType controller = ForceControllerType::kProposed;
  double controller_gain = 0.0;  // fundamental k, m/s per N (0 = configured default)
};

// A path offset the commander wants (PATH_OFFSET, validated by the bridge): m in the path frame,
// for the controller's path-offset clear count `clears` (control/path_offset_limiter.h).
struct PathOffsetRequest {
  double lateral = 0.0;  // m along y_P
  double depth = 0.0;    // m along z_P
  std::int64_t clears = 0;
};

std::optional<ForceControllerType> parseForceController(const std::string& name);

}  // namespace robdvt
