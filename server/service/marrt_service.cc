#include "server/service/marrt_service.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <vector>

#include <glog/logging.h>

#include "absl/strings/str_cat.h"

#include "server/service/calibrate_reactor.h"
#include "server/service/ingest_reactor.h"
#include "server/service/status_mapping.h"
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

std::string LogTag(const std::string& session_id, const std::string& camera_id, const Caller& caller) {
  return absl::StrCat("session=", session_id, " camera=", camera_id, " peer=", caller.peer,
                      caller.principal.empty() ? "" : absl::StrCat(" principal=", caller.principal));
}

absl::Status ServiceOptions::Check() const {
  if (max_sessions < 1) return absl::InvalidArgumentError("--max-sessions must be at least 1");
  if (max_cameras_per_session < 1) return absl::InvalidArgumentError("--max-cameras-per-session must be at least 1");
  if (max_calibrations < 0) return absl::InvalidArgumentError("--max-calibrations must be at least 0");
  if (tracking_threads < 0 || tracking_threads > kMaxTrackingThreads) {
    return absl::InvalidArgumentError(
        absl::StrCat("--tracking-threads must lie in [0, ", kMaxTrackingThreads, "] (0: the usable cores)"));
  }
  if (!(max_fps_per_session >= 0.0) || !std::isfinite(max_fps_per_session)) {
    return absl::InvalidArgumentError("--max-fps-per-session must be a finite number >= 0 (0: no limit)");
  }
  if (max_queued_responses < 1) return absl::InvalidArgumentError("max_queued_responses must be at least 1");
  if (absl::Status s = capacity.Check(); !s.ok()) return s;
  if (absl::Status s = limits.Check(); !s.ok()) return s;
  return pipeline_defaults.Check();
}

MarrtService::MarrtService(const ServiceOptions& options) : context_(options) {
  if (context_.options.idle_timeout_s > 0.0) reaper_ = std::thread([this] { ReapIdleStreams(); });
}

MarrtService::~MarrtService() {
  {
    absl::MutexLock lock(&reaper_mu_);
    reaper_stop_ = true;
  }
  if (reaper_.joinable()) reaper_.join();
}

absl::StatusOr<Caller> MarrtService::Identify(grpc::CallbackServerContext* context) {
  Caller caller;
  caller.peer = context->peer();
  if (context_.options.tokens == nullptr) return caller;
  std::optional<absl::string_view> authorization;
  const auto& metadata = context->client_metadata();
  if (auto it = metadata.find("authorization"); it != metadata.end()) {
    authorization = absl::string_view(it->second.data(), it->second.size());
  }
  absl::StatusOr<std::string> principal = context_.options.tokens->Authenticate(authorization);
  if (!principal.ok()) {
    context_.metrics.streams_unauthenticated++;
    LOG(WARNING) << "peer=" << caller.peer << " refused: " << principal.status().message();
    return principal.status();
  }
  caller.principal = *std::move(principal);
  return caller;
}

absl::StatusOr<Caller> MarrtService::Accept(grpc::CallbackServerContext* context) {
  absl::StatusOr<Caller> caller = Identify(context);
  if (!caller.ok()) return caller.status();
  if (context_.shutting_down) {
    context_.metrics.streams_refused++;
    return absl::UnavailableError(
        "the server is shutting down (draining): connect again, a balancer sends you to another replica");
  }
  return caller;
}

grpc::ServerBidiReactor<v1::TrackRequest, v1::TrackResponse>* MarrtService::Track(
    grpc::CallbackServerContext* context) {
  using Refused = RefusedReactor<grpc::ServerBidiReactor<v1::TrackRequest, v1::TrackResponse>>;
  absl::MutexLock lock(&context_.streams_mu);
  absl::StatusOr<Caller> caller = Accept(context);
  if (!caller.ok()) return new Refused(ToGrpcStatus(caller.status()));
  auto* reactor = new TrackReactor(&context_, context, *std::move(caller));
  context_.streams.insert(reactor);
  return reactor;
}

grpc::ServerWriteReactor<v1::TrackResponse>* MarrtService::Ingest(grpc::CallbackServerContext* context,
                                                                  const v1::IngestRequest* request) {
  using Refused = RefusedReactor<grpc::ServerWriteReactor<v1::TrackResponse>>;
  absl::MutexLock lock(&context_.streams_mu);
  absl::StatusOr<Caller> caller = Accept(context);
  if (!caller.ok()) return new Refused(ToGrpcStatus(caller.status()));
  auto* reactor = new IngestReactor(&context_, context, *request, *std::move(caller));
  context_.ingests.insert(reactor);
  return reactor;
}

grpc::ServerReadReactor<v1::CalibrateRequest>* MarrtService::Calibrate(grpc::CallbackServerContext* context,
                                                                       v1::CalibrateResponse* result) {
  using Refused = RefusedReactor<grpc::ServerReadReactor<v1::CalibrateRequest>>;
  absl::MutexLock lock(&context_.streams_mu);
  absl::StatusOr<Caller> caller = Accept(context);
  if (!caller.ok()) return new Refused(ToGrpcStatus(caller.status()));
  if (context_.calibrate_streams >= context_.options.max_calibrations) {
    context_.metrics.streams_refused++;
    return new Refused(
        grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                     absl::StrCat("the server runs its maximum of ", context_.options.max_calibrations,
                                  " calibrations at once (--max-calibrations); try again when one ends")));
  }
  ++context_.calibrate_streams;
  auto* reactor = new CalibrateReactor(&context_, result);
  context_.calibrate_reactors.insert(reactor);
  return reactor;
}

void MarrtService::ReapIdleStreams() {
  const double timeout_s = context_.options.idle_timeout_s;
  const absl::Duration period = absl::Seconds(std::clamp(timeout_s / 8.0, 0.05, 1.0));
  for (;;) {
    {
      absl::MutexLock lock(&reaper_mu_);
      if (reaper_mu_.AwaitWithTimeout(absl::Condition(&reaper_stop_), period)) return;
    }
    const auto now = std::chrono::steady_clock::now();
    absl::MutexLock lock(&context_.streams_mu);
    for (TrackReactor* stream : context_.streams) stream->Reap(now, timeout_s);
    for (IngestReactor* ingest : context_.ingests) ingest->Reap(now, timeout_s);
    for (CalibrateReactor* calibration : context_.calibrate_reactors) calibration->Reap(now, timeout_s);
  }
}

int MarrtService::BeginDrain(double grace_s, const std::string& reason) {
  absl::MutexLock lock(&context_.streams_mu);
  context_.shutting_down = true;
  v1::DrainNotice notice;
  notice.set_grace_s(grace_s);
  notice.set_reason(reason);
  for (TrackReactor* stream : context_.streams) stream->NotifyDrain(notice);
  for (IngestReactor* ingest : context_.ingests) ingest->NotifyDrain(notice);
  const int told = static_cast<int>(context_.streams.size() + context_.ingests.size());
  context_.metrics.drain_notices += told;
  return told;
}

void MarrtService::BeginShutdown() {
  absl::MutexLock lock(&context_.streams_mu);
  context_.shutting_down = true;
  LOG(INFO) << "shutting down: ending " << context_.streams.size() + context_.ingests.size() << " open stream(s)";
  for (TrackReactor* stream : context_.streams) stream->BeginShutdown();
  for (IngestReactor* ingest : context_.ingests) ingest->BeginShutdown();
}

bool MarrtService::draining() {
  absl::MutexLock lock(&context_.streams_mu);
  return context_.shutting_down;
}

int MarrtService::active_streams() {
  absl::MutexLock lock(&context_.streams_mu);
  return static_cast<int>(context_.streams.size() + context_.ingests.size());
}

}  // namespace marrt
