// Why the controller dropped an EXAM_COMMAND: the kind (CONTROLLER_STATUS.command_rejection_kind)
// and its stable name. This is the one definition: robdvt._core exports it to Python
// (robdvt._core.REJECTION_KINDS), so no client matches the text of a reason.
#pragma once

#include <array>
#include <cstdint>

namespace robdvt {

enum class RejectionKind : std::int32_t {
  kNone = 0,
  kMalformed = 1,          // the bytes are not an exam_command_t (truncated, bad lengths)
  kInvalidField = 2,       // a field is unknown, non-finite or outside its limit (the reason names it)
  kOwnedByAnother = 3,     // another commander owns the controller: a command without takeover,
                           // or a heartbeat of a commander that was taken over
  kNotOwner = 4,           // a heartbeat while nobody owns the controller: its sender never did,
                           // or fell silent past commander_timeout (a commander lapse)
  kStaleCommandId = 5,     // the owner's command id is not above its last accepted one
  kUnknownHeartbeat = 6,   // the owner's heartbeat names a command other than its last accepted one
                           // (that command was lost or refused)
  kInboxFull = 7,          // the loop's command inbox was full
  kUnauthenticated = 8,    // no valid HMAC under this session's key (lcm/message_auth.h): sent
                           // by a process without the key, or altered on the way
  kReplayed = 9,           // an authentic message whose auth_counter its sender used already
};

struct RejectionKindInfo {
  RejectionKind kind;
  const char* name;         // snake_case, stable
  const char* description;  // one line for a person
};

inline constexpr std::array<RejectionKindInfo, 10> kRejectionKinds{{
    {RejectionKind::kNone, "none", "no command was rejected"},
    {RejectionKind::kMalformed, "malformed", "the message is not a well-formed exam_command_t"},
    {RejectionKind::kInvalidField, "invalid_field",
     "a field is unknown, non-finite or outside its limit"},
    {RejectionKind::kOwnedByAnother, "owned_by_another",
     "another commander owns the controller (only a HOLD or RETRACT with takeover may stop it)"},
    {RejectionKind::kNotOwner, "not_owner",
     "a heartbeat while nobody owns the controller (its sender fell silent too long)"},
    {RejectionKind::kStaleCommandId, "stale_command_id",
     "the command id is not above the owner's last accepted one"},
    {RejectionKind::kUnknownHeartbeat, "unknown_heartbeat",
     "a heartbeat for a command the controller did not accept"},
    {RejectionKind::kInboxFull, "inbox_full", "the controller's command inbox was full"},
    {RejectionKind::kUnauthenticated, "unauthenticated",
     "the message has no valid MAC under this session's key (a process without the key sent it)"},
    {RejectionKind::kReplayed, "replayed",
     "the message's auth_counter was used already (a copy of an earlier message)"},
}};

const char* rejectionKindName(RejectionKind kind);

}  // namespace robdvt
