// The Ingest stream's reactor (FraGra, thesis 4.2.1, server side): the server opens the source
// itself (v4l2, RTSP, a file or URL, a GStreamer pipeline) on a thread of its own, feeds its
// frames to the session's worker and streams one TrackResponse per frame back. Live sources go
// through the latest-frame-wins mailbox (a frame the worker cannot take in time is answered
// DROPPED); files and other finite sources wait for the worker, so no frame is lost. The stream
// ends at the end of the source, after `max_frames`, when the client cancels, or at shutdown.
#pragma once

#include <atomic>
#include <chrono>
#include <memory>
#include <optional>
#include <thread>

#include <grpcpp/grpcpp.h>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "marrt/v1/marrt.grpc.pb.h"
#include "server/service/response_outbox.h"
#include "server/service/response_tally.h"
#include "server/service/service_context.h"
#include "server/service/session_config_proto.h"
#include "server/service/session_worker.h"

namespace marrt {

class IngestReactor final : public grpc::ServerWriteReactor<v1::TrackResponse>, public ResponseSink {
 public:
  IngestReactor(ServiceContext* context, grpc::CallbackServerContext* call, const v1::IngestRequest& request,
                Caller caller);

  // Server drain: one response carrying `notice` (once the source is open).
  void NotifyDrain(const v1::DrainNotice& notice);
  // Server shutdown: stop reading the source, answer what is pending, finish with UNAVAILABLE.
  void BeginShutdown();
  // The service's reaper: a client that has not taken a response for `timeout_s` is cancelled.
  void Reap(std::chrono::steady_clock::time_point now, double timeout_s);

  void Send(v1::TrackResponse response) override;
  void OnWorkerDrained() override;
  void OnWriteDone(bool ok) override;
  void OnCancel() override;
  void OnDone() override;

 private:
  void Start(const v1::IngestRequest& request) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void RunSource(v1::IngestRequest request);
  // Opens the source and feeds the worker until the source ends or the stream stops.
  absl::Status ReadSource(const v1::IngestRequest& request);
  void EndLocked(grpc::Status status) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void MaybeFinishLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  ServiceContext* const context_;
  grpc::CallbackServerContext* const call_;
  const Caller caller_;
  SessionConfig config_;
  std::shared_ptr<SharedMap> shared_map_;  // cameras that join this session over Track share its map
  bool admitted_ = false;
  std::atomic<bool> stop_{false};
  std::thread source_thread_;
  std::unique_ptr<SessionWorker> worker_;  // created and driven by the source thread

  absl::Mutex mu_;
  ResponseOutbox outbox_ ABSL_GUARDED_BY(mu_);
  bool cancelled_ ABSL_GUARDED_BY(mu_) = false;
  bool source_done_ ABSL_GUARDED_BY(mu_) = true;  // false while the source thread runs
  bool worker_drained_ ABSL_GUARDED_BY(mu_) = true;
  std::optional<grpc::Status> final_status_ ABSL_GUARDED_BY(mu_);
  bool finished_ ABSL_GUARDED_BY(mu_) = false;
  ResponseTally tally_ ABSL_GUARDED_BY(mu_);
};

}  // namespace marrt
