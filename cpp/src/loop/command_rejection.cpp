#include "robdvt/loop/command_rejection.h"

namespace robdvt {

const char* rejectionKindName(RejectionKind kind) {
  for (const RejectionKindInfo& info : kRejectionKinds) {
    if (info.kind == kind) return info.name;
  }
  return "unknown";
}

}  // namespace robdvt
