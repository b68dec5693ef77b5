#include "server/service/service_metrics.h"

#include "absl/strings/str_cat.h"

namespace marrt {

void ServiceMetrics::CountRejection(const std::string& field) {
  absl::MutexLock lock(&mu_);
  ++rejections_[field];
}

int64_t ServiceMetrics::Rejections(const std::string& field) const {
  absl::MutexLock lock(&mu_);
  auto it = rejections_.find(field);
  return it == rejections_.end() ? 0 : it->second;
}

std::string ServiceMetrics::Summary() const {
  std::string s = absl::StrCat("streams_opened=", streams_opened.load(), " streams_refused=", streams_refused.load(),
                               " frames_received=", frames_received.load(), " frames_processed=", frames_processed.load(),
                               " frames_dropped=", frames_dropped.load(), " frames_rejected=", frames_rejected.load(),
                               " controls=", controls_received.load());
  absl::MutexLock lock(&mu_);
  for (const auto& [field, n] : rejections_) absl::StrAppend(&s, " rejected[", field, "]=", n);
  return s;
}

}  // namespace marrt
