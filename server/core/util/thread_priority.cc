#include "server/core/util/thread_priority.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "absl/strings/str_cat.h"

namespace marrt {
namespace {

id_t ThisThreadId() { return static_cast<id_t>(syscall(SYS_gettid)); }

}  // namespace

int ThisThreadNiceness() {
  errno = 0;
  const int nice = getpriority(PRIO_PROCESS, ThisThreadId());
  return errno == 0 ? nice : 0;
}

absl::Status LowerThisThreadPriority(int increment) {
  if (increment < 0 || increment > 19) {
    return absl::InvalidArgumentError(
        absl::StrCat("a thread's niceness increment must lie in [0, 19], got ", increment));
  }
  if (increment == 0) return absl::OkStatus();
  const int target = std::min(19, ThisThreadNiceness() + increment);
  if (setpriority(PRIO_PROCESS, ThisThreadId(), target) != 0) {
    return absl::InternalError(
        absl::StrCat("setpriority(", target, ") of thread ", ThisThreadId(), ": ", std::strerror(errno)));
  }
  return absl::OkStatus();
}

}  // namespace marrt
