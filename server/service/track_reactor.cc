#include "server/service/track_reactor.h"

#include <cmath>

#include <utility>

#include <glog/logging.h>

#include "absl/strings/str_cat.h"
#include "server/core/util/field_error.h"
#include "server/service/frame_proto.h"
#include "server/service/reaction_guard.h"
#include "server/service/response_proto.h"
#include "server/service/session_affinity.h"
#include "server/service/status_mapping.h"

namespace marrt {

TrackReactor::TrackReactor(ServiceContext* context, grpc::CallbackServerContext* call, Caller caller)
    : context_(context),
      call_(call),
      caller_(std::move(caller)),
      outbox_(context->options.max_queued_responses),
      frame_rate_(context->options.max_fps_per_session) {
  StartRead(&request_);
}

void TrackReactor::OnReadDone(bool ok) {
  absl::MutexLock lock(&mu_);
  last_read_ = std::chrono::steady_clock::now();
  if (!ok) {
    // The client half-closed (or the call is going away): answer what is pending, then finish.
    reading_ = false;
    EndStream(grpc::Status::OK, /*discard_pending=*/false);
    return;
  }
  if (final_status_) {
    reading_ = false;
    MaybeFinishLocked();
    return;
  }
  std::optional<grpc::Status> failed;
  GuardReaction(
      "request", [&]() ABSL_NO_THREAD_SAFETY_ANALYSIS { HandleRequest(); }, &failed);
  if (failed) {
    context_->metrics.CountRejection("internal");
    EndStream(*failed, /*discard_pending=*/true);
  }
  if (!final_status_) {
    request_.Clear();
    StartRead(&request_);
  } else {
    reading_ = false;
    MaybeFinishLocked();
  }
}

void TrackReactor::HandleRequest() {
  switch (request_.kind_case()) {
    case v1::TrackRequest::kOpen: HandleOpen(request_.open()); break;
    case v1::TrackRequest::kFrame: HandleFrame(request_.mutable_frame()); break;
    case v1::TrackRequest::kControl: HandleControl(request_.control()); break;
    default:
      context_->metrics.frames_rejected++;
      context_->metrics.CountRejection("request.kind");
      EndStream(grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                             "request.kind: a TrackRequest must hold `open`, `frame` or `control`"),
                true);
      break;
  }
}

void TrackReactor::HandleOpen(const v1::SessionOpen& open) {
  if (opened_) {
    context_->metrics.CountRejection("request.open");
    EndStream(grpc::Status(grpc::StatusCode::FAILED_PRECONDITION, "request.open: the session is already open"), true);
    return;
  }
  // Before any work sized by the open message (meshes): past capacity it is not worth parsing.
  if (absl::Status busy = context_->capacity.Admit(context_->registry.active_cameras()); !busy.ok()) {
    context_->metrics.streams_refused++;
    context_->metrics.streams_over_capacity++;
    call_->AddTrailingMetadata("grpc-retry-pushback-ms", context_->capacity.RetryPushbackMs());
    LOG(WARNING) << "peer=" << caller_.peer << " refused: " << busy.message();
    EndStream(ToGrpcStatus(busy), true);
    return;
  }
  absl::StatusOr<SessionConfig> config = SessionConfigFromProto(open, context_->options.pipeline_defaults,
                                                                context_->calibrations, context_->options.limits);
  if (config.ok()) {
    if (absl::Status st = ApplySessionHeader(call_->client_metadata(), "open.session_id", &config->session_id);
        !st.ok())
      config = st;
  }
  if (!config.ok()) {
    context_->metrics.streams_refused++;
    context_->metrics.CountRejection(ErrorField(config.status()));
    EndStream(ToGrpcStatus(config.status()), true);
    return;
  }
  absl::StatusOr<SessionRegistry::Admission> admission =
      context_->registry.Admit(config->session_id, config->camera_id, open.join_mode() == v1::JOIN_MODE_CREATE,
                               open.join_mode() == v1::JOIN_MODE_JOIN, caller_.principal);
  if (!admission.ok()) {
    context_->metrics.streams_refused++;
    EndStream(ToGrpcStatus(admission.status()), true);
    return;
  }
  config->session_id = admission->session_id;
  // The slot is held from here: whatever happens below must give it back.
  absl::StatusOr<std::unique_ptr<SessionWorker>> worker = absl::UnknownError("not created");
  const absl::Status created = RunGuarded("open", [&] {
    worker = SessionWorker::Create(*config, context_->options.limits.image, &context_->metrics, this,
                                   &context_->tracking, admission->shared_map, /*joins=*/!admission->created);
  });
  if (!created.ok()) worker = created;
  if (!worker.ok()) {
    context_->registry.Leave(config->session_id, config->camera_id);
    context_->metrics.streams_refused++;
    context_->metrics.CountRejection(ErrorField(worker.status()));
    EndStream(ToGrpcStatus(worker.status()), true);
    return;
  }
  opened_ = true;
  config_ = *config;
  context_->metrics.streams_opened++;
  worker_drained_ = false;
  worker_ = std::move(*worker);
  v1::TrackResponse started = SessionStartedResponse(config_, admission->created);
  started.mutable_started()->set_server_id(context_->options.server_id);
  EnqueueLocked(std::move(started));
  opened_at_ = std::chrono::steady_clock::now();
  LOG(INFO) << LogTag() << " opened (" << config_.intrinsics.width << "x" << config_.intrinsics.height
            << (admission->created ? ", created" : ", joined") << ")";
}

void TrackReactor::HandleFrame(v1::Frame* frame) {
  if (!opened_) {
    context_->metrics.streams_refused++;
    context_->metrics.CountRejection("request.open");
    EndStream(grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                           "request.open: the first message of a Track stream must be `open`"),
              true);
    return;
  }
  context_->metrics.frames_received++;
  const uint64_t index = next_frame_index_++;
  if (!frame_rate_.Allow()) {
    context_->metrics.CountDrop("rate_limited");
    context_->metrics.frames_rate_limited++;
    v1::TrackResponse dropped = DroppedResponse(config_, index, *frame, v1::DROP_REASON_RATE_LIMITED);
    dropped.set_note(absl::StrCat("more than ", context_->options.max_fps_per_session,
                                  " frames a second (the server's --max-fps-per-session)"));
    EnqueueLocked(std::move(dropped));
    return;
  }
  const absl::Status valid = ValidateFrame(*frame, config_.intrinsics, context_->options.limits);
  if (!valid.ok()) {
    context_->metrics.frames_rejected++;
    context_->metrics.CountRejection(ErrorField(valid));
    context_->metrics.CountOutcome("rejected", ErrorField(valid));
    v1::TrackResponse rejected = FrameResponseHeader(config_, index, *frame);
    FillFrameError(valid, &rejected);
    EnqueueLocked(std::move(rejected));
    return;
  }
  PendingFrame pending;
  pending.frame_index = index;
  pending.frame = std::move(*frame);
  std::optional<PendingFrame> displaced = worker_->Offer(std::move(pending));
  if (displaced) {
    context_->metrics.CountDrop("superseded");
    EnqueueLocked(DroppedResponse(config_, displaced->frame_index, displaced->frame, v1::DROP_REASON_SUPERSEDED));
  }
}

void TrackReactor::HandleControl(const v1::Control& control) {
  context_->metrics.controls_received++;
  if (!opened_) {
    context_->metrics.CountRejection("request.open");
    EndStream(grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                           "request.open: the first message of a Track stream must be `open`"),
              true);
    return;
  }
  switch (control.kind_case()) {
    case v1::Control::kReset: worker_->RequestReset(); break;
    case v1::Control::kClose: {
      v1::TrackResponse ack = SessionResponse(config_);
      ack.mutable_control()->mutable_close();
      EnqueueLocked(std::move(ack));
      EndStream(grpc::Status::OK, /*discard_pending=*/false);
      break;
    }
    case v1::Control::kSetScale: {
      absl::StatusOr<ScaleReference> reference =
          ScaleReferenceFromProto(control.set_scale(), config_.intrinsics, "control.set_scale");
      if (!reference.ok()) {
        AnswerControlErrorLocked(reference.status());
        break;
      }
      worker_->RequestScale(std::move(*reference));
      break;
    }
    case v1::Control::kPlaceAnchor: {
      const v1::PlaceAnchor& place = control.place_anchor();
      absl::Status status = absl::OkStatus();
      if (place.anchor_id().empty() || place.anchor_id().size() > 128) {
        status = InvalidField("control.place_anchor.anchor_id", "must have 1 to 128 characters");
      }
      if (!std::isfinite(place.u()) || !std::isfinite(place.v())) {
        status = InvalidField("control.place_anchor.u", "u and v must be finite pixel coordinates");
      }
      if (!status.ok()) {
        AnswerControlErrorLocked(status);
        break;
      }
      if (!worker_->RequestAnchor(place.anchor_id(), place.u(), place.v())) {
        const absl::Status busy =
            FieldError(absl::StatusCode::kResourceExhausted, "control.place_anchor",
                       absl::StrCat("more than ", SessionWorker::kMaxPendingAnchors, " anchor requests are waiting"));
        AnswerControlErrorLocked(busy);
      }
      break;
    }
    default:
      AnswerControlErrorLocked(
          InvalidField("control.kind", "a Control must hold `reset`, `place_anchor`, `set_scale` or `close`"));
      break;
  }
}

void TrackReactor::AnswerControlErrorLocked(const absl::Status& status) {
  context_->metrics.CountRejection(ErrorField(status));
  EnqueueLocked(ControlErrorResponse(config_, status));
}

void TrackReactor::EndStream(grpc::Status status, bool discard_pending) {
  if (!final_status_) final_status_ = std::move(status);
  if (worker_) worker_->Drain(discard_pending);
  MaybeFinishLocked();
}

void TrackReactor::Reap(std::chrono::steady_clock::time_point now, double timeout_s) {
  if (!mu_.TryLock()) return;
  bool cancel = false;
  if (!finished_ && !cancelled_ && outbox_.StalledFor(now, timeout_s)) {
    context_->metrics.streams_idle_ended++;
    LOG(INFO) << LogTag() << " took no response for more than " << timeout_s << " s; cancelling the stream";
    cancel = true;
  } else if (!final_status_ && reading_ && std::chrono::duration<double>(now - last_read_).count() > timeout_s) {
    context_->metrics.streams_idle_ended++;
    LOG(INFO) << LogTag() << " idle for more than " << timeout_s << " s; ending the stream";
    EndStream(grpc::Status(grpc::StatusCode::DEADLINE_EXCEEDED, absl::StrCat("the stream sent nothing for ", timeout_s,
                                                                             " s (the server's --idle-timeout-s)")),
              /*discard_pending=*/true);
  }
  mu_.Unlock();
  // Outside the lock: OnCancel takes it. The call stays valid: OnDone waits for the reaper's lock.
  if (cancel) call_->TryCancel();
}

void TrackReactor::NotifyDrain(const v1::DrainNotice& notice) {
  absl::MutexLock lock(&mu_);
  if (!opened_) return;
  v1::TrackResponse response = SessionResponse(config_);
  *response.mutable_draining() = notice;
  EnqueueLocked(std::move(response));
}

void TrackReactor::BeginShutdown() {
  absl::MutexLock lock(&mu_);
  EndStream(grpc::Status(grpc::StatusCode::UNAVAILABLE, "the server is shutting down"), /*discard_pending=*/false);
}

void TrackReactor::Send(v1::TrackResponse response) {
  absl::MutexLock lock(&mu_);
  EnqueueLocked(std::move(response));
}

void TrackReactor::OnWorkerDrained() {
  absl::MutexLock lock(&mu_);
  worker_drained_ = true;
  MaybeFinishLocked();
}

std::string TrackReactor::LogTag() const { return marrt::LogTag(config_.session_id, config_.camera_id, caller_); }

void TrackReactor::EnqueueLocked(v1::TrackResponse response) {
  tally_.Count(response);
  if (cancelled_ || finished_) return;
  // A client that does not read keeps the newest answers.
  if (outbox_.Push(std::move(response))) context_->metrics.CountRejection("response.queue_full");
  WriteNextLocked();
}

void TrackReactor::WriteNextLocked() {
  if (cancelled_ || finished_) return;
  if (const v1::TrackResponse* next = outbox_.StartNext()) StartWrite(next);
}

void TrackReactor::OnWriteDone(bool ok) {
  absl::MutexLock lock(&mu_);
  outbox_.WriteDone();
  if (!ok) {
    // The client is gone; nothing more can be written.
    cancelled_ = true;
    outbox_.Clear();
    EndStream(grpc::Status(grpc::StatusCode::CANCELLED, "write failed: the client went away"), true);
    return;
  }
  WriteNextLocked();
  MaybeFinishLocked();
}

void TrackReactor::OnCancel() {
  absl::MutexLock lock(&mu_);
  cancelled_ = true;
  outbox_.Clear();
  EndStream(grpc::Status::CANCELLED, /*discard_pending=*/true);
}

void TrackReactor::MaybeFinishLocked() {
  if (finished_ || !final_status_ || !worker_drained_ || outbox_.writing()) return;
  if (!outbox_.empty() && !cancelled_) return;
  // Finishing with a read outstanding is allowed; its OnReadDone(false) follows.
  finished_ = true;
  // Free the session's slot before the client learns the stream ended, so it can open again.
  if (opened_) {
    context_->registry.Leave(config_.session_id, config_.camera_id);
    LOG(INFO) << LogTag() << " closed (" << (final_status_->ok() ? "OK" : final_status_->error_message())
              << "): " << tally_.frames << " frames, " << tally_.posed << " posed, " << tally_.lost << " lost, "
              << tally_.dropped << " dropped, " << tally_.rejected << " rejected in "
              << std::chrono::duration<double>(std::chrono::steady_clock::now() - opened_at_).count() << " s";
  }
  Finish(*final_status_);
}

void TrackReactor::OnDone() {
  {
    absl::MutexLock lock(&context_->streams_mu);
    context_->streams.erase(this);
  }
  std::unique_ptr<SessionWorker> worker;
  {
    absl::MutexLock lock(&mu_);
    worker = std::move(worker_);
  }
  if (worker) worker->Join();
  delete this;
}

}  // namespace marrt
