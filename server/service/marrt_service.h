// The marrt.v1.MarrtService service (gRPC callback API). Track streams get a TrackReactor each,
// Ingest streams an IngestReactor (the server opens the source with GStreamer), Calibrate
// streams a CalibrateReactor. On SIGINT/SIGTERM, BeginDrain() tells every open stream and refuses
// new ones; BeginShutdown() then ends the streams still open cleanly.
#pragma once

#include <memory>
#include <string>
#include <thread>

#include "marrt/v1/marrt.grpc.pb.h"
#include "server/service/service_context.h"

namespace marrt {

class MarrtService final : public v1::MarrtService::CallbackService {
 public:
  explicit MarrtService(const ServiceOptions& options);
  ~MarrtService() override;

  grpc::ServerBidiReactor<v1::TrackRequest, v1::TrackResponse>* Track(grpc::CallbackServerContext* context) override;
  grpc::ServerWriteReactor<v1::TrackResponse>* Ingest(grpc::CallbackServerContext* context,
                                                      const v1::IngestRequest* request) override;
  grpc::ServerReadReactor<v1::CalibrateRequest>* Calibrate(grpc::CallbackServerContext* context,
                                                           v1::CalibrateResponse* result) override;

  // Refuses new streams (UNAVAILABLE) and sends every open Track and Ingest stream a DrainNotice:
  // it will be ended in `grace_s`. Returns the streams told.
  int BeginDrain(double grace_s, const std::string& reason);
  // Refuses new streams and ends the open ones after their pending frames are answered.
  void BeginShutdown();

  const ServiceMetrics& metrics() const { return context_.metrics; }
  // For the front ends beside the gRPC service that count what they refuse (the WebSocket gateway).
  ServiceMetrics* mutable_metrics() { return &context_.metrics; }
  int active_streams();
  bool draining();
  int active_sessions() const { return context_.registry.active_sessions(); }
  int max_sessions() const { return context_.registry.max_sessions(); }
  int active_cameras() const { return context_.registry.active_cameras(); }
  double cpu_cores_used() const { return context_.capacity.used_cores(); }
  double cpu_cores_usable() const { return context_.capacity.usable_cores(); }
  int tracking_threads() const { return context_.tracking.threads(); }
  int tracking_queued() const { return context_.tracking.queued(); }
  // The bearer tokens calls must carry; null when none are needed.
  const TokenTable* tokens() const { return context_.options.tokens.get(); }

 private:
  // The caller of an rpc, or UNAUTHENTICATED when tokens are required and this one's is wrong.
  absl::StatusOr<Caller> Identify(grpc::CallbackServerContext* context);
  // Identify, and refused while the server shuts down.
  absl::StatusOr<Caller> Accept(grpc::CallbackServerContext* context)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(context_.streams_mu);
  // Ends Track streams idle for longer than options.idle_timeout_s, until the service goes.
  void ReapIdleStreams();

  ServiceContext context_;
  absl::Mutex reaper_mu_;
  bool reaper_stop_ ABSL_GUARDED_BY(reaper_mu_) = false;
  std::thread reaper_;
};

}  // namespace marrt
