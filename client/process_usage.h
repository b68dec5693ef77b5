// What a process on this machine has used so far, from /proc: CPU time (user + system) and its
// resident memory now and at its peak. marrt-load samples the server with it (--server-pid) to
// report the cores and memory a number of sessions costs. Linux only.
#pragma once

#include <sys/types.h>

#include "absl/status/statusor.h"

namespace marrt::client {

struct ProcessUsage {
  double cpu_s = 0.0;         // utime + stime
  double rss_mib = 0.0;       // VmRSS
  double peak_rss_mib = 0.0;  // VmHWM
};

// Errors name the pid: no such process, or /proc not readable or not as expected.
absl::StatusOr<ProcessUsage> SampleProcess(pid_t pid);

}  // namespace marrt::client
