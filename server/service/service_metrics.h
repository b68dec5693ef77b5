// Counters of the service: what was received, processed, dropped (and why), rejected (and
// which field). Every bad input and every drop is counted here; the counters are logged at
// shutdown and read by the tests.
#pragma once

#include <atomic>
#include <cstdint>
#include <map>
#include <string>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"

namespace marrt {

class ServiceMetrics {
 public:
  std::atomic<int64_t> streams_opened{0};
  std::atomic<int64_t> streams_refused{0};
  std::atomic<int64_t> frames_received{0};
  std::atomic<int64_t> frames_processed{0};
  std::atomic<int64_t> frames_dropped{0};
  std::atomic<int64_t> frames_rejected{0};
  std::atomic<int64_t> controls_received{0};

  // Counts a rejection under the field that caused it ("frame.raw.data").
  void CountRejection(const std::string& field);
  int64_t Rejections(const std::string& field) const;
  std::string Summary() const;

 private:
  mutable absl::Mutex mu_;
  std::map<std::string, int64_t> rejections_ ABSL_GUARDED_BY(mu_);
};

}  // namespace marrt
