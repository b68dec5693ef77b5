#include "server/service/marrt_service.h"

#include <vector>

#include <glog/logging.h>

#include "server/service/calibrate_reactor.h"
#include "server/service/ingest_reactor.h"
#include "server/service/track_reactor.h"

namespace marrt {
namespace {

// A stream refused before it starts: finishes at once with `status`.
template <typename Reactor>
class RefusedReactor final : public Reactor {
 public:
  explicit RefusedReactor(grpc::Status status) { this->Finish(std::move(status)); }
  void OnDone() override { delete this; }
};

}  // namespace

absl::Status ServiceOptions::Check() const {
  if (max_sessions < 1) return absl::InvalidArgumentError("--max-sessions must be at least 1");
  if (max_queued_responses < 1) return absl::InvalidArgumentError("max_queued_responses must be at least 1");
  if (absl::Status s = image_limits.Check(); !s.ok()) return s;
  return pipeline_defaults.Check();
}

MarrtService::MarrtService(const ServiceOptions& options) : context_(options) {}

grpc::ServerBidiReactor<v1::TrackRequest, v1::TrackResponse>* MarrtService::Track(grpc::CallbackServerContext*) {
  absl::MutexLock lock(&context_.streams_mu);
  if (context_.shutting_down) {
    context_.metrics.streams_refused++;
    return new RefusedReactor<grpc::ServerBidiReactor<v1::TrackRequest, v1::TrackResponse>>(grpc::Status(grpc::StatusCode::UNAVAILABLE, "the server is shutting down"));
  }
  auto* reactor = new TrackReactor(&context_);
  context_.streams.insert(reactor);
  return reactor;
}

grpc::ServerWriteReactor<v1::TrackResponse>* MarrtService::Ingest(grpc::CallbackServerContext*,
                                                                  const v1::IngestRequest* request) {
  absl::MutexLock lock(&context_.streams_mu);
  if (context_.shutting_down) {
    context_.metrics.streams_refused++;
    return new RefusedReactor<grpc::ServerWriteReactor<v1::TrackResponse>>(
        grpc::Status(grpc::StatusCode::UNAVAILABLE, "the server is shutting down"));
  }
  auto* reactor = new IngestReactor(&context_, *request);
  context_.ingests.insert(reactor);
  return reactor;
}

grpc::ServerReadReactor<v1::CalibrationRequest>* MarrtService::Calibrate(grpc::CallbackServerContext*,
                                                                         v1::CalibrationResult* result) {
  return new CalibrateReactor(&context_, result);
}

void MarrtService::BeginShutdown() {
  absl::MutexLock lock(&context_.streams_mu);
  context_.shutting_down = true;
  LOG(INFO) << "shutting down: ending " << context_.streams.size() + context_.ingests.size() << " open stream(s)";
  for (TrackReactor* stream : context_.streams) stream->BeginShutdown();
  for (IngestReactor* ingest : context_.ingests) ingest->BeginShutdown();
}

int MarrtService::active_streams() {
  absl::MutexLock lock(&context_.streams_mu);
  return static_cast<int>(context_.streams.size() + context_.ingests.size());
}

}  // namespace marrt
