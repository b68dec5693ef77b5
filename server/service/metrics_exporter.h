// Prometheus metrics of a running server on `--metrics-listen HOST:PORT` (GET /metrics, text
// format), served by prometheus-cpp's exposer. Everything is read at scrape time from the
// service's own counters (ServiceMetrics) and its session registry, so nothing is counted twice:
//   marrt_build_info{version,revision}                 gauge 1
//   marrt_sessions_active, marrt_sessions_max          gauges
//   marrt_streams_total{outcome}                       opened|refused|unauthenticated|idle_ended
//   marrt_frames_received_total
//   marrt_frames_total{outcome,reason}                 tracked|initializing|lost|dropped|rejected
//   marrt_rejections_total{field}
//   marrt_controls_total, marrt_ingest_reconnects_total
//   marrt_stage_duration_seconds{stage}                histogram (the pipeline's stages, decode)
//   marrt_frame_latency_seconds                        histogram (frame received -> answered)
#pragma once

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "server/service/marrt_service.h"

namespace prometheus {
class Exposer;
}

namespace marrt {

class MetricsExporter {
 public:
  // Serves `service`'s metrics on `listen` (port 0: a free one); `service` must outlive it.
  static absl::StatusOr<std::unique_ptr<MetricsExporter>> Start(const std::string& listen, MarrtService* service);
  ~MetricsExporter();

  int port() const { return port_; }

 private:
  MetricsExporter() = default;
  std::unique_ptr<prometheus::Exposer> exposer_;
  std::shared_ptr<class ServiceCollectable> collectable_;
  int port_ = 0;
};

}  // namespace marrt
