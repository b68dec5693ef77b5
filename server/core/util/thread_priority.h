// Background work below tracking: the threads of a session's local bundle adjustment and depth
// estimation run nicer than its tracking thread, so that on a busy machine the frame a camera is
// waiting for gets the cores first (issue 17: sessions share the machine deliberately). Linux
// scheduling priority is per thread; raising one's own niceness needs no privilege.
#pragma once

#include "absl/status/status.h"

namespace marrt {

// Makes the calling thread `increment` (0..19) nicer than it is now; 0 does nothing. Errors name
// the cause (the scheduler refused, or the platform has no per-thread priority).
absl::Status LowerThisThreadPriority(int increment);

// The calling thread's niceness (-20..19).
int ThisThreadNiceness();

}  // namespace marrt
