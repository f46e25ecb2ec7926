#include "robdvt/loop/command_arbiter.h"

#include <cstdio>

namespace robdvt {

std::int64_t CommandArbiter::owner(double robot_time) const {
  return owner_ != 0 && robot_time - last_heard_ <= owner_timeout_ ? owner_ : 0;
}

CommandArbiter::Decision CommandArbiter::judge(const ExamCommand& message, double robot_time) {
  Decision decision;
  const std::int64_t current = owner(robot_time);
  if (message.owner_id == current) {
    if (message.heartbeat) {
      if (message.command_id != last_command_id_) {
        decision.kind = RejectionKind::kUnknownHeartbeat;
        decision.reason = "heartbeat for command " + std::to_string(message.command_id) +
                          ", but the last accepted command of owner " + std::to_string(current) +
                          " is " + std::to_string(last_command_id_);
        return decision;
      }
      decision.verdict = Verdict::kHeartbeat;
    } else {
      if (message.command_id <= last_command_id_) {
        decision.kind = RejectionKind::kStaleCommandId;
        decision.reason = "field 'command_id': " + std::to_string(message.command_id) +
                          " is not above owner " + std::to_string(current) +
                          "'s last accepted command " + std::to_string(last_command_id_);
        return decision;
      }
      decision.verdict = Verdict::kCommand;
      last_command_id_ = message.command_id;
    }
    last_heard_ = robot_time;
    return decision;
  }
  if (message.heartbeat) {
    decision.kind = current == 0 ? RejectionKind::kNotOwner : RejectionKind::kOwnedByAnother;
    decision.reason = "heartbeat from " + std::to_string(message.owner_id) +
                      (current == 0 ? std::string(", which does not own the controller")
                                    : ", but owner " + std::to_string(current) + " holds it");
    return decision;
  }
  const bool stop = message.mode == ExamMode::kHold || message.mode == ExamMode::kRetract;
  if (current != 0 && !(message.takeover && stop)) {
    char silence[32];
    std::snprintf(silence, sizeof silence, "%.3f", robot_time - last_heard_);
    decision.kind = RejectionKind::kOwnedByAnother;
    decision.reason = "owner " + std::to_string(current) + " holds the controller (heard " +
                      silence + " s ago); " + std::to_string(message.owner_id) +
                      " may take over only with a HOLD or RETRACT with 'takeover' set";
    return decision;
  }
  owner_ = message.owner_id;
  last_command_id_ = message.command_id;
  last_heard_ = robot_time;
  decision.verdict = Verdict::kCommand;
  return decision;
}

}  // namespace robdvt
