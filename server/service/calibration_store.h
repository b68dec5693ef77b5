// Calibrations the server keeps by name: a Calibrate stream with `store_as` puts its result
// here, and a Track session may open with `calibration_name` instead of explicit intrinsics.
// In memory, per server process.
#pragma once

#include <map>
#include <optional>
#include <string>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "server/core/camera/camera_intrinsics.h"

namespace marrt {

class CalibrationStore {
 public:
  void Put(const std::string& name, const CameraIntrinsics& intrinsics) {
    absl::MutexLock lock(&mu_);
    calibrations_[name] = intrinsics;
  }
  std::optional<CameraIntrinsics> Get(const std::string& name) const {
    absl::MutexLock lock(&mu_);
    auto it = calibrations_.find(name);
    if (it == calibrations_.end()) return std::nullopt;
    return it->second;
  }

 private:
  mutable absl::Mutex mu_;
  std::map<std::string, CameraIntrinsics> calibrations_ ABSL_GUARDED_BY(mu_);
};

}  // namespace marrt
