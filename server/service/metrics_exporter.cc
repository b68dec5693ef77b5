#include "server/service/metrics_exporter.h"

#include <exception>
#include <limits>
#include <utility>
#include <vector>

#include <prometheus/collectable.h>
#include <prometheus/exposer.h>
#include <prometheus/metric_family.h>

#include "absl/strings/str_cat.h"
#include "server/core/util/version.h"

namespace marrt {

using prometheus::ClientMetric;
using prometheus::MetricFamily;
using prometheus::MetricType;

class ServiceCollectable final : public prometheus::Collectable {
 public:
  explicit ServiceCollectable(MarrtService* service) : service_(service) {}

  std::vector<MetricFamily> Collect() const override {
    const ServiceMetrics& m = service_->metrics();
    const ServiceMetrics::Snapshot snap = m.Take();
    std::vector<MetricFamily> out;
    out.push_back(Family("marrt_build_info", "The server's version and git revision.", MetricType::Gauge,
                         {Gauge({{"version", ProjectVersion()}, {"revision", GitRevision()}}, 1.0)}));
    out.push_back(Family("marrt_sessions_active", "Sessions held now (Track and Ingest).", MetricType::Gauge,
                         {Gauge({}, service_->active_sessions())}));
    out.push_back(Family("marrt_sessions_max", "The server's --max-sessions.", MetricType::Gauge,
                         {Gauge({}, service_->max_sessions())}));
    out.push_back(Family("marrt_streams_total", "Streams by outcome.", MetricType::Counter,
                         {Counter({{"outcome", "opened"}}, m.streams_opened.load()),
                          Counter({{"outcome", "refused"}}, m.streams_refused.load()),
                          Counter({{"outcome", "unauthenticated"}}, m.streams_unauthenticated.load()),
                          Counter({{"outcome", "idle_ended"}}, m.streams_idle_ended.load()),
                          Counter({{"outcome", "over_capacity"}}, m.streams_over_capacity.load())}));
    out.push_back(
        Family("marrt_cpu_cores_used",
               "The server's CPU time per second, averaged over a few seconds (what admission control reads).",
               MetricType::Gauge, {Gauge({}, service_->cpu_cores_used())}));
    out.push_back(Family("marrt_cpu_cores_usable", "The cores the server may use (affinity, cgroup quota).",
                         MetricType::Gauge, {Gauge({}, service_->cpu_cores_usable())}));
    out.push_back(Family("marrt_cameras_active", "Streams (cameras) open in all sessions.", MetricType::Gauge,
                         {Gauge({}, service_->active_cameras())}));
    out.push_back(Family("marrt_tracking_threads", "Threads that track the sessions' frames (--tracking-threads).",
                         MetricType::Gauge, {Gauge({}, service_->tracking_threads())}));
    out.push_back(Family("marrt_tracking_queued",
                         "Sessions waiting for a tracking thread now (each with a frame or a control to run).",
                         MetricType::Gauge, {Gauge({}, service_->tracking_queued())}));
    out.push_back(Family("marrt_draining", "1 once the server drains (SIGTERM): new streams are refused.",
                         MetricType::Gauge, {Gauge({}, service_->draining() ? 1.0 : 0.0)}));
    out.push_back(Family("marrt_drain_notices_total", "Streams told that the server drains.", MetricType::Counter,
                         {Counter({}, m.drain_notices.load())}));
    out.push_back(Family("marrt_frames_received_total", "Frames received (pushed by clients or read by Ingest).",
                         MetricType::Counter, {Counter({}, m.frames_received.load())}));
    std::vector<ClientMetric> outcomes;
    for (const auto& [key, n] : snap.outcomes) {
      outcomes.push_back(Counter({{"outcome", key.first}, {"reason", key.second}}, static_cast<double>(n)));
    }
    out.push_back(Family("marrt_frames_total",
                         "Frames by outcome: tracked, initializing, lost, dropped (reason), "
                         "rejected (reason: the field).",
                         MetricType::Counter, std::move(outcomes)));
    std::vector<ClientMetric> rejections;
    for (const auto& [field, n] : snap.rejections)
      rejections.push_back(Counter({{"field", field}}, static_cast<double>(n)));
    out.push_back(Family("marrt_rejections_total", "Rejected requests, frames and controls by the field at fault.",
                         MetricType::Counter, std::move(rejections)));
    std::vector<ClientMetric> socket_closes;
    for (const auto& [reason, n] : snap.socket_closes)
      socket_closes.push_back(Counter({{"reason", reason}}, static_cast<double>(n)));
    out.push_back(Family("marrt_websocket_closes_total",
                         "WebSockets the gateway (--http-listen) closed itself, by reason: a full server, a "
                         "refused query, or a transport fault.",
                         MetricType::Counter, std::move(socket_closes)));
    out.push_back(Family("marrt_controls_total", "Control messages received.", MetricType::Counter,
                         {Counter({}, m.controls_received.load())}));
    out.push_back(Family("marrt_ingest_reconnects_total", "Reconnect attempts of server-opened live sources.",
                         MetricType::Counter, {Counter({}, m.ingest_reconnects.load())}));
    std::vector<ClientMetric> stages;
    for (const auto& [stage, h] : snap.stages) stages.push_back(Histogram({{"stage", stage}}, h));
    out.push_back(Family("marrt_stage_duration_seconds", "Time per pipeline stage per frame.", MetricType::Histogram,
                         std::move(stages)));
    out.push_back(Family("marrt_frame_latency_seconds", "From a frame's arrival at the server to its answer.",
                         MetricType::Histogram, {Histogram({}, snap.frame_latency)}));
    return out;
  }

 private:
  using Labels = std::vector<ClientMetric::Label>;
  static MetricFamily Family(std::string name, std::string help, MetricType type, std::vector<ClientMetric> metrics) {
    MetricFamily family;
    family.name = std::move(name);
    family.help = std::move(help);
    family.type = type;
    family.metric = std::move(metrics);
    return family;
  }
  static ClientMetric Gauge(Labels labels, double value) {
    ClientMetric metric;
    metric.label = std::move(labels);
    metric.gauge.value = value;
    return metric;
  }
  static ClientMetric Counter(Labels labels, double value) {
    ClientMetric metric;
    metric.label = std::move(labels);
    metric.counter.value = value;
    return metric;
  }
  static ClientMetric Histogram(Labels labels, const DurationHistogram& h) {
    ClientMetric metric;
    metric.label = std::move(labels);
    metric.histogram.sample_count = h.count;
    metric.histogram.sample_sum = h.sum_s;
    uint64_t cumulative = 0;
    for (size_t i = 0; i < h.counts.size(); ++i) {
      cumulative += h.counts[i];
      ClientMetric::Bucket bucket;
      bucket.cumulative_count = cumulative;
      bucket.upper_bound = i < DurationHistogram::kBounds.size() ? DurationHistogram::kBounds[i]
                                                                 : std::numeric_limits<double>::infinity();
      metric.histogram.bucket.push_back(bucket);
    }
    return metric;
  }

  MarrtService* const service_;
};

absl::StatusOr<std::unique_ptr<MetricsExporter>> MetricsExporter::Start(const std::string& listen,
                                                                        MarrtService* service) {
  std::unique_ptr<MetricsExporter> exporter(new MetricsExporter());
  try {
    // civetweb takes "host:port"; it throws when it cannot bind.
    exporter->exposer_ = std::make_unique<prometheus::Exposer>(listen, /*num_threads=*/1);
  } catch (const std::exception& e) {
    return absl::UnavailableError(absl::StrCat("--metrics-listen ", listen, ": cannot listen: ", e.what()));
  }
  exporter->collectable_ = std::make_shared<ServiceCollectable>(service);
  exporter->exposer_->RegisterCollectable(exporter->collectable_);
  const std::vector<int> ports = exporter->exposer_->GetListeningPorts();
  if (ports.empty()) return absl::UnavailableError(absl::StrCat("--metrics-listen ", listen, ": no port bound"));
  exporter->port_ = ports.front();
  return exporter;
}

MetricsExporter::~MetricsExporter() = default;

}  // namespace marrt
