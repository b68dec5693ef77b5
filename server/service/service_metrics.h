// Counters of the service: what was received, processed (and with what outcome), dropped (and
// why), rejected (and which field), and how long the stages and the frames took. Every bad input
// and every drop is counted here; the counters are logged at shutdown, read by the tests and
// exported to Prometheus (server/service/metrics_exporter.h) from a Snapshot().
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <map>
#include <string>
#include <utility>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"

namespace marrt {

// Durations in fixed buckets (seconds, upper bounds; one more for +Inf), as Prometheus
// histograms have them.
struct DurationHistogram {
  static constexpr std::array<double, 13> kBounds = {0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05,
                                                     0.1,    0.25,  0.5,    1.0,   2.5,  10.0};
  std::array<uint64_t, kBounds.size() + 1> counts{};  // per bucket, not cumulative
  uint64_t count = 0;
  double sum_s = 0.0;
  void Observe(double seconds);
};

class ServiceMetrics {
 public:
  std::atomic<int64_t> streams_opened{0};
  std::atomic<int64_t> streams_refused{0};
  std::atomic<int64_t> streams_unauthenticated{0};
  std::atomic<int64_t> streams_idle_ended{0};
  std::atomic<int64_t> streams_over_capacity{0};  // refused by the CPU admission control (also in refused)
  std::atomic<int64_t> frames_received{0};
  std::atomic<int64_t> frames_processed{0};
  std::atomic<int64_t> frames_dropped{0};
  std::atomic<int64_t> frames_rejected{0};
  std::atomic<int64_t> frames_rate_limited{0};  // also counted in frames_dropped
  std::atomic<int64_t> controls_received{0};
  std::atomic<int64_t> ingest_reconnects{0};
  std::atomic<int64_t> drain_notices{0};  // streams told the server drains

  // Counts a rejection under the field that caused it ("frame.raw.data").
  void CountRejection(const std::string& field);
  int64_t Rejections(const std::string& field) const;
  // A frame's outcome: "tracked" (a pose), "initializing", "lost", "dropped" with the drop
  // reason ("superseded", "blurred", ...), or "rejected" (reason: the field).
  void CountOutcome(const std::string& outcome, const std::string& reason = "");
  // A frame dropped for `reason`: frames_dropped and the outcome together.
  void CountDrop(const std::string& reason);
  // A WebSocket the gateway closed itself, before or beside the Track stream it bridges to
  // (websocket_gateway.h): "socket_limit", "text_message", "not_a_track_request", ...
  void CountSocketClose(const std::string& reason);
  void ObserveStage(const std::string& stage, double seconds);
  // From a frame's arrival at the server to its response handed to the stream.
  void ObserveFrameLatency(double seconds);

  struct Snapshot {
    std::map<std::string, int64_t> rejections;                        // field -> count
    std::map<std::pair<std::string, std::string>, int64_t> outcomes;  // (outcome, reason) -> count
    std::map<std::string, int64_t> socket_closes;                     // reason -> count
    std::map<std::string, DurationHistogram> stages;
    DurationHistogram frame_latency;
  };
  Snapshot Take() const;
  std::string Summary() const;

 private:
  mutable absl::Mutex mu_;
  std::map<std::string, int64_t> rejections_ ABSL_GUARDED_BY(mu_);
  std::map<std::pair<std::string, std::string>, int64_t> outcomes_ ABSL_GUARDED_BY(mu_);
  std::map<std::string, int64_t> socket_closes_ ABSL_GUARDED_BY(mu_);
  std::map<std::string, DurationHistogram> stages_ ABSL_GUARDED_BY(mu_);
  DurationHistogram frame_latency_ ABSL_GUARDED_BY(mu_);
};

}  // namespace marrt
