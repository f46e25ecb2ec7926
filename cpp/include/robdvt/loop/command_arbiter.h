// Who may command the controller: one owner at a time. Runs where EXAM_COMMANDs arrive (the LCM
// thread), on robot time; allocates only for rejection reasons.
//   - No owner, or the owner silent for longer than owner_timeout (robot time): any command
//     claims the controller for its owner_id.
//   - The owner: a command needs a command_id above its last accepted one; a heartbeat must
//     repeat the last accepted id (it keeps the owner alive and carries no command).
//   - Anyone else, while the owner is alive: rejected, except a HOLD or RETRACT with `takeover`
//     set (anyone may stop the robot), which makes its sender the owner.
#pragma once

#include <cstdint>
#include <string>

#include "robdvt/loop/command_rejection.h"
#include "robdvt/loop/exam_command.h"

namespace robdvt {

class CommandArbiter {
 public:
  explicit CommandArbiter(double owner_timeout) : owner_timeout_(owner_timeout) {}

  enum class Verdict { kCommand, kHeartbeat, kRejected };
  struct Decision {
    Verdict verdict = Verdict::kRejected;
    RejectionKind kind = RejectionKind::kNone;  // for kRejected: which rule refused it
    std::string reason;  // for kRejected: what was wrong, naming the field
  };

  // Judges `message` (decoded and validated) received at `robot_time` (s).
  Decision judge(const ExamCommand& message, double robot_time);

  // The owner now (0: none, or silent beyond owner_timeout at `robot_time`).
  std::int64_t owner(double robot_time) const;
  // Robot time the owner was last heard, s.
  double lastHeard() const { return last_heard_; }

 private:
  double owner_timeout_;
  std::int64_t owner_ = 0;
  std::int64_t last_command_id_ = 0;
  double last_heard_ = 0.0;
};

}  // namespace robdvt
