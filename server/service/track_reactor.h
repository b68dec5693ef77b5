// The Track stream's reactor (gRPC callback API): validates what the client sends, hands frames
// to the session's worker, and writes responses back, one write in flight. Reactions never
// block; heavy work is on the worker thread. The stream finishes once reading has ended (the
// client half-closed, sent `close`, cancelled, or the server is shutting down), the worker has
// drained and every response is written.
#pragma once

#include <chrono>
#include <memory>
#include <optional>
#include <string>

#include <grpcpp/grpcpp.h>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "marrt/v1/marrt.grpc.pb.h"
#include "server/service/rate_limiter.h"
#include "server/service/response_outbox.h"
#include "server/service/response_tally.h"
#include "server/service/service_context.h"
#include "server/service/session_config_proto.h"
#include "server/service/session_worker.h"

namespace marrt {

class TrackReactor final : public grpc::ServerBidiReactor<v1::TrackRequest, v1::TrackResponse>, public ResponseSink {
 public:
  TrackReactor(ServiceContext* context, grpc::CallbackServerContext* call, Caller caller);

  // Server drain: one response carrying `notice` (after the session started; none before).
  void NotifyDrain(const v1::DrainNotice& notice);
  // Server shutdown: stop taking frames, answer the pending ones, finish with UNAVAILABLE.
  void BeginShutdown();
  // Called by the service's reaper (holding the streams' lock, so the reactor stays alive): ends
  // the stream with DEADLINE_EXCEEDED when the client sent nothing for longer than `timeout_s`,
  // and cancels it when the client has not taken a response for that long (it stopped reading,
  // and would otherwise hold its slot for ever). A reactor busy in a reaction is not idle.
  void Reap(std::chrono::steady_clock::time_point now, double timeout_s);

  // ResponseSink (worker thread).
  void Send(v1::TrackResponse response) override;
  void OnWorkerDrained() override;

  // gRPC reactions.
  void OnReadDone(bool ok) override;
  void OnWriteDone(bool ok) override;
  void OnCancel() override;
  void OnDone() override;

 private:
  void HandleRequest() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void HandleOpen(const v1::SessionOpen& open) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void HandleFrame(v1::Frame* frame) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void HandleControl(const v1::Control& control) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // A control that cannot be handled: counted, and answered with the error (no frame state).
  void AnswerControlErrorLocked(const absl::Status& status) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // Ends reading and asks the worker to drain; the stream finishes with `status` afterwards.
  void EndStream(grpc::Status status, bool discard_pending) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void EnqueueLocked(v1::TrackResponse response) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void WriteNextLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void MaybeFinishLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // "session=… camera=… peer=… [principal=…]": what every log line of the stream starts with.
  std::string LogTag() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  ServiceContext* const context_;
  grpc::CallbackServerContext* const call_;
  const Caller caller_;
  v1::TrackRequest request_;

  absl::Mutex mu_;
  bool opened_ ABSL_GUARDED_BY(mu_) = false;
  SessionConfig config_ ABSL_GUARDED_BY(mu_);
  std::unique_ptr<SessionWorker> worker_ ABSL_GUARDED_BY(mu_);
  uint64_t next_frame_index_ ABSL_GUARDED_BY(mu_) = 0;
  ResponseOutbox outbox_ ABSL_GUARDED_BY(mu_);
  RateLimiter frame_rate_ ABSL_GUARDED_BY(mu_);
  bool reading_ ABSL_GUARDED_BY(mu_) = true;
  std::chrono::steady_clock::time_point last_read_ ABSL_GUARDED_BY(mu_) = std::chrono::steady_clock::now();
  bool cancelled_ ABSL_GUARDED_BY(mu_) = false;
  bool worker_drained_ ABSL_GUARDED_BY(mu_) = true;  // true while there is no worker
  std::optional<grpc::Status> final_status_ ABSL_GUARDED_BY(mu_);
  bool finished_ ABSL_GUARDED_BY(mu_) = false;
  std::chrono::steady_clock::time_point opened_at_ ABSL_GUARDED_BY(mu_);
  ResponseTally tally_ ABSL_GUARDED_BY(mu_);
};

}  // namespace marrt
