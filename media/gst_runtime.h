// GStreamer process set-up for the ingest sources (thesis 4.2.1, FraGra): gst_init is called
// exactly once per process, whichever thread gets there first; later calls return the first
// outcome. Complexity: O(1) after the first call.
#pragma once

#include "absl/status/status.h"

namespace marrt {

// Initialises GStreamer (without touching argv). Thread-safe; an Internal error if it failed.
absl::Status EnsureGstreamerInitialized();

}  // namespace marrt
