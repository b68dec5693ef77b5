#include "server/service/service_metrics.h"

#include <algorithm>

#include "absl/strings/str_cat.h"

namespace marrt {

void DurationHistogram::Observe(double seconds) {
  const auto it = std::lower_bound(kBounds.begin(), kBounds.end(), seconds);
  ++counts[static_cast<size_t>(it - kBounds.begin())];
  ++count;
  sum_s += seconds;
}

void ServiceMetrics::CountRejection(const std::string& field) {
  absl::MutexLock lock(&mu_);
  ++rejections_[field];
}

int64_t ServiceMetrics::Rejections(const std::string& field) const {
  absl::MutexLock lock(&mu_);
  auto it = rejections_.find(field);
  return it == rejections_.end() ? 0 : it->second;
}

void ServiceMetrics::CountOutcome(const std::string& outcome, const std::string& reason) {
  absl::MutexLock lock(&mu_);
  ++outcomes_[{outcome, reason}];
}

void ServiceMetrics::CountDrop(const std::string& reason) {
  frames_dropped++;
  CountOutcome("dropped", reason);
}

void ServiceMetrics::CountSocketClose(const std::string& reason) {
  absl::MutexLock lock(&mu_);
  ++socket_closes_[reason];
}

void ServiceMetrics::ObserveStage(const std::string& stage, double seconds) {
  absl::MutexLock lock(&mu_);
  stages_[stage].Observe(seconds);
}

void ServiceMetrics::ObserveFrameLatency(double seconds) {
  absl::MutexLock lock(&mu_);
  frame_latency_.Observe(seconds);
}

ServiceMetrics::Snapshot ServiceMetrics::Take() const {
  absl::MutexLock lock(&mu_);
  return Snapshot{rejections_, outcomes_, socket_closes_, stages_, frame_latency_};
}

std::string ServiceMetrics::Summary() const {
  std::string s = absl::StrCat(
      "streams_opened=", streams_opened.load(), " streams_refused=", streams_refused.load(),
      " streams_unauthenticated=", streams_unauthenticated.load(), " streams_idle_ended=", streams_idle_ended.load(),
      " streams_over_capacity=", streams_over_capacity.load(), " frames_received=", frames_received.load(),
      " frames_processed=", frames_processed.load(), " frames_dropped=", frames_dropped.load(),
      " frames_rate_limited=", frames_rate_limited.load(), " frames_rejected=", frames_rejected.load(),
      " controls=", controls_received.load());
  absl::MutexLock lock(&mu_);
  for (const auto& [field, n] : rejections_) absl::StrAppend(&s, " rejected[", field, "]=", n);
  for (const auto& [reason, n] : socket_closes_) absl::StrAppend(&s, " websocket_closed[", reason, "]=", n);
  return s;
}

}  // namespace marrt
