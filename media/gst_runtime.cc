#include "media/gst_runtime.h"

#include <gst/gst.h>

#include <string>

#include "absl/strings/str_cat.h"

namespace marrt {

absl::Status EnsureGstreamerInitialized() {
  // A function-local static is initialised once, thread-safely (C++11 magic statics).
  static const absl::Status* const kOutcome = [] {
    GError* error = nullptr;
    if (!gst_init_check(nullptr, nullptr, &error)) {
      const std::string message = error != nullptr ? error->message : "unknown error";
      if (error != nullptr) g_error_free(error);
      return new absl::Status(absl::InternalError(absl::StrCat("GStreamer failed to initialise: ", message)));
    }
    return new absl::Status(absl::OkStatus());
  }();
  return *kOutcome;
}

}  // namespace marrt
