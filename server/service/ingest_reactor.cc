#include "server/service/ingest_reactor.h"

#include <glog/logging.h>

#include "absl/strings/str_cat.h"
#include "media/gst_source.h"
#include "server/core/util/field_error.h"
#include "server/service/reaction_guard.h"
#include "server/service/response_proto.h"
#include "server/service/session_affinity.h"
#include "server/service/status_mapping.h"

namespace marrt {
namespace {

// A captured grey frame's stamps, as a client's frame would carry them (its pixels go to the
// worker decoded: PendingFrame::decoded).
v1::Frame FrameStamps(const CapturedFrame& captured) {
  v1::Frame frame;
  frame.set_timestamp_s(captured.timestamp_s);
  frame.set_client_sequence(static_cast<uint64_t>(captured.index));
  return frame;
}

}  // namespace

IngestReactor::IngestReactor(ServiceContext* context, grpc::CallbackServerContext* call,
                             const v1::IngestRequest& request, Caller caller)
    : context_(context), call_(call), caller_(std::move(caller)), outbox_(context->options.max_queued_responses) {
  absl::MutexLock lock(&mu_);
  std::optional<grpc::Status> failed;
  GuardReaction(
      "request", [&]() ABSL_NO_THREAD_SAFETY_ANALYSIS { Start(request); }, &failed);
  if (failed) {
    context_->metrics.CountRejection("internal");
    if (!source_thread_.joinable()) source_done_ = true;  // the thread never started
    if (admitted_ && source_done_) {
      context_->registry.Leave(config_.session_id, config_.camera_id);
      admitted_ = false;
    }
    EndLocked(*failed);
  }
}

void IngestReactor::Reap(std::chrono::steady_clock::time_point now, double timeout_s) {
  if (!mu_.TryLock()) return;
  const bool cancel = !finished_ && !cancelled_ && outbox_.StalledFor(now, timeout_s);
  if (cancel) {
    context_->metrics.streams_idle_ended++;
    LOG(INFO) << LogTag(config_.session_id, config_.camera_id, caller_) << " took no response for more than "
              << timeout_s << " s; cancelling the ingest";
  }
  mu_.Unlock();
  if (cancel) call_->TryCancel();  // outside the lock: OnCancel takes it
}

void IngestReactor::Start(const v1::IngestRequest& request) {
  if (request.source().empty()) {
    context_->metrics.CountRejection("request.source");
    EndLocked(grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                           "request.source: is empty (v4l2:///dev/videoN, rtsp://…, file:///…, gst:…)"));
    return;
  }
  if (request.source().size() > 4096) {
    context_->metrics.CountRejection("request.source");
    EndLocked(grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "request.source: is longer than 4096 characters"));
    return;
  }
  // The policy first: a refused source costs nothing and reveals nothing (not even whether a
  // file exists).
  absl::StatusOr<std::string> source = context_->options.ingest_policy.Resolve(request.source());
  if (!source.ok()) {
    context_->metrics.streams_refused++;
    context_->metrics.CountRejection("request.source");
    EndLocked(ToGrpcStatus(PrefixField(source.status(), "request.source")));
    return;
  }
  absl::StatusOr<SessionConfig> config = SessionConfigFromProto(request.session(), context_->options.pipeline_defaults,
                                                                context_->calibrations, context_->options.limits);
  if (!config.ok()) {
    context_->metrics.streams_refused++;
    context_->metrics.CountRejection(ErrorField(config.status()));
    EndLocked(ToGrpcStatus(PrefixField(config.status(), "request.session")));
    return;
  }
  if (absl::Status st = ApplySessionHeader(call_->client_metadata(), "request.session.session_id", &config->session_id);
      !st.ok()) {
    context_->metrics.streams_refused++;
    context_->metrics.CountRejection(ErrorField(st));
    EndLocked(ToGrpcStatus(st));
    return;
  }
  if (absl::Status busy = context_->capacity.Admit(context_->registry.active_cameras()); !busy.ok()) {
    context_->metrics.streams_refused++;
    context_->metrics.streams_over_capacity++;
    call_->AddTrailingMetadata("grpc-retry-pushback-ms", context_->capacity.RetryPushbackMs());
    LOG(WARNING) << "peer=" << caller_.peer << " ingest refused: " << busy.message();
    EndLocked(ToGrpcStatus(busy));
    return;
  }
  absl::StatusOr<SessionRegistry::Admission> admission = context_->registry.Admit(
      config->session_id, config->camera_id, /*require_new=*/true, /*require_existing=*/false, caller_.principal);
  if (!admission.ok()) {
    context_->metrics.streams_refused++;
    EndLocked(ToGrpcStatus(admission.status()));
    return;
  }
  admitted_ = true;
  config_ = *config;
  config_.session_id = admission->session_id;
  shared_map_ = admission->shared_map;
  context_->metrics.streams_opened++;
  source_done_ = false;
  v1::IngestRequest resolved = request;
  resolved.set_source(*source);
  source_thread_ = std::thread([this, resolved] { RunSource(resolved); });
}

void IngestReactor::RunSource(v1::IngestRequest request) {
  absl::Status end;
  const absl::Status guarded = RunGuarded("ingest", [&] { end = ReadSource(request); });
  if (!guarded.ok()) end = guarded;
  if (!end.ok())
    LOG(WARNING) << LogTag(config_.session_id, config_.camera_id, caller_) << " ingest " << request.source() << ": "
                 << end;
  absl::MutexLock lock(&mu_);
  source_done_ = true;
  EndLocked(ToGrpcStatus(end));
  if (worker_) worker_->Drain(/*discard_pending=*/false);
  MaybeFinishLocked();
}

absl::Status IngestReactor::ReadSource(const v1::IngestRequest& request) {
  SourceOptions options;
  options.limits = context_->options.limits.image;
  options.policy = &context_->options.ingest_policy;
  absl::StatusOr<std::unique_ptr<GstFrameSource>> source = GstFrameSource::Open(request.source(), options);
  absl::Status end = absl::OkStatus();
  if (!source.ok()) {
    end = source.status();
  } else {
    absl::StatusOr<std::unique_ptr<SessionWorker>> worker = SessionWorker::Create(
        config_, context_->options.limits.image, &context_->metrics, this, &context_->tracking, shared_map_);
    if (!worker.ok()) {
      end = worker.status();
    } else {
      {
        absl::MutexLock lock(&mu_);
        worker_drained_ = false;
      }
      worker_ = std::move(*worker);
      v1::TrackResponse started = SessionStartedResponse(config_);
      started.mutable_started()->set_server_id(context_->options.server_id);
      Send(std::move(started));
      LOG(INFO) << LogTag(config_.session_id, config_.camera_id, caller_) << " ingest reading " << request.source();
      const bool live = (*source)->stats().live;
      int64_t counted_reconnects = 0;
      uint64_t index = 0;
      while (!stop_.load() && (request.max_frames() == 0 || index < request.max_frames())) {
        absl::StatusOr<std::optional<CapturedFrame>> captured = (*source)->Next(0.5);
        if (const int64_t reconnects = (*source)->stats().reconnect_attempts; reconnects > counted_reconnects) {
          context_->metrics.ingest_reconnects += reconnects - counted_reconnects;
          counted_reconnects = reconnects;
        }
        if (absl::IsDeadlineExceeded(captured.status())) continue;  // a live source reconnecting
        if (!captured.ok()) {
          end = captured.status();
          break;
        }
        if (!captured->has_value()) break;  // the end of a file
        const cv::Mat& image = (**captured).image;
        if (image.cols != config_.intrinsics.width || image.rows != config_.intrinsics.height) {
          end =
              InvalidField("request.session.camera",
                           absl::StrCat("the source gives ", image.cols, "x", image.rows, " frames but the camera is ",
                                        config_.intrinsics.width, "x", config_.intrinsics.height));
          break;
        }
        context_->metrics.frames_received++;
        PendingFrame pending;
        pending.frame_index = index++;
        pending.frame = FrameStamps(**captured);
        pending.decoded = (**captured).image;
        if (!live) {
          while (!stop_.load() && !worker_->WaitForEmptyMailbox(absl::Milliseconds(200))) {
          }
        }
        std::optional<PendingFrame> displaced = worker_->Offer(std::move(pending));
        if (displaced) {
          context_->metrics.CountDrop("superseded");
          Send(DroppedResponse(config_, displaced->frame_index, displaced->frame, v1::DROP_REASON_SUPERSEDED));
        }
      }
    }
  }
  return end;
}

void IngestReactor::NotifyDrain(const v1::DrainNotice& notice) {
  v1::TrackResponse response;
  {
    absl::MutexLock lock(&mu_);
    if (!admitted_) return;
    response = SessionResponse(config_);
  }
  *response.mutable_draining() = notice;
  Send(std::move(response));  // takes the lock itself
}

void IngestReactor::BeginShutdown() {
  stop_.store(true);
  absl::MutexLock lock(&mu_);
  EndLocked(grpc::Status(grpc::StatusCode::UNAVAILABLE, "the server is shutting down"));
}

void IngestReactor::Send(v1::TrackResponse response) {
  absl::MutexLock lock(&mu_);
  tally_.Count(response);
  if (cancelled_ || finished_) return;
  if (outbox_.Push(std::move(response))) context_->metrics.CountRejection("response.queue_full");
  if (const v1::TrackResponse* next = outbox_.StartNext()) StartWrite(next);
}

void IngestReactor::OnWorkerDrained() {
  absl::MutexLock lock(&mu_);
  worker_drained_ = true;
  MaybeFinishLocked();
}

void IngestReactor::OnWriteDone(bool ok) {
  absl::MutexLock lock(&mu_);
  outbox_.WriteDone();
  if (!ok) {
    cancelled_ = true;
    stop_.store(true);
    outbox_.Clear();
    EndLocked(grpc::Status(grpc::StatusCode::CANCELLED, "write failed: the client went away"));
  } else if (!finished_ && !cancelled_) {
    if (const v1::TrackResponse* next = outbox_.StartNext()) StartWrite(next);
  }
  MaybeFinishLocked();
}

void IngestReactor::OnCancel() {
  stop_.store(true);
  absl::MutexLock lock(&mu_);
  cancelled_ = true;
  outbox_.Clear();
  EndLocked(grpc::Status::CANCELLED);
}

void IngestReactor::EndLocked(grpc::Status status) {
  if (!final_status_) final_status_ = std::move(status);
  if (source_done_ && !worker_drained_ && worker_) worker_->Drain(/*discard_pending=*/cancelled_);
  MaybeFinishLocked();
}

void IngestReactor::MaybeFinishLocked() {
  if (finished_ || !final_status_ || !source_done_ || !worker_drained_ || outbox_.writing()) return;
  if (!outbox_.empty() && !cancelled_) return;
  finished_ = true;
  // Free the session's slot before the client learns the stream ended, so it can open again.
  if (admitted_) {
    context_->registry.Leave(config_.session_id, config_.camera_id);
    LOG(INFO) << LogTag(config_.session_id, config_.camera_id, caller_) << " ingest closed ("
              << (final_status_->ok() ? "OK" : final_status_->error_message()) << "): " << tally_.frames << " frames, "
              << tally_.posed << " posed, " << tally_.lost << " lost, " << tally_.dropped << " dropped, "
              << tally_.rejected << " rejected";
  }
  Finish(*final_status_);
}

void IngestReactor::OnDone() {
  stop_.store(true);
  {
    absl::MutexLock lock(&context_->streams_mu);
    context_->ingests.erase(this);
  }
  if (source_thread_.joinable()) source_thread_.join();
  if (worker_) worker_->Join();
  delete this;
}

}  // namespace marrt
