#include "server/service/session_worker.h"

#include <algorithm>
#include <utility>

#include <glog/logging.h>
#include <opencv2/imgproc.hpp>

#include "server/core/util/field_error.h"
#include "server/core/util/timing.h"
#include "server/service/frame_proto.h"
#include "server/service/reaction_guard.h"
#include "server/service/response_proto.h"

namespace marrt {

absl::StatusOr<std::unique_ptr<SessionWorker>> SessionWorker::Create(SessionConfig config, ImageLimits limits,
                                                                     ServiceMetrics* metrics, ResponseSink* sink,
                                                                     TrackingExecutor* executor,
                                                                     std::shared_ptr<SharedMap> shared_map,
                                                                     bool joins) {
  SessionSetup setup;
  setup.pipeline = config.pipeline;
  setup.register_options = config.register_options;
  setup.outputs = config.outputs;
  setup.anchors = config.anchors;
  setup.models = config.models;
  setup.map_output = config.map_output;
  absl::StatusOr<std::unique_ptr<Session>> session =
      Session::Create(config.intrinsics, setup, std::move(shared_map), joins);
  if (!session.ok()) {
    if (absl::IsFailedPrecondition(session.status())) {
      return FieldError(absl::StatusCode::kFailedPrecondition, "open.outputs.composite", session.status().message());
    }
    return PrefixField(session.status(), "open");
  }
  return std::make_unique<SessionWorker>(std::move(config), std::move(*session), limits, metrics, sink, executor);
}

SessionWorker::SessionWorker(SessionConfig config, std::unique_ptr<Session> session, ImageLimits limits,
                             ServiceMetrics* metrics, ResponseSink* sink, TrackingExecutor* executor)
    : config_(std::move(config)),
      session_(std::move(session)),
      limits_(limits),
      metrics_(metrics),
      sink_(sink),
      executor_(executor) {
  CHECK(executor_ != nullptr) << "a session worker needs the tracking pool";
}

SessionWorker::~SessionWorker() {
  Drain(/*discard_pending=*/true);
  Join();
}

void SessionWorker::Join() {
  absl::MutexLock lock(&done_->mu);
  done_->mu.Await(absl::Condition(&done_->done));
}

void SessionWorker::WakeLocked() {
  if (scheduled_ || finished_) return;
  scheduled_ = true;
  executor_->Schedule(this);
}

bool SessionWorker::HasWorkLocked() const {
  return !mailbox_.empty() || reset_requested_ || scale_requested_.has_value() || !anchors_requested_.empty() ||
         draining_;
}

std::optional<PendingFrame> SessionWorker::Offer(PendingFrame frame) {
  absl::MutexLock lock(&mu_);
  std::optional<PendingFrame> displaced = mailbox_.Put(std::move(frame));
  WakeLocked();
  return displaced;
}

bool SessionWorker::WaitForEmptyMailbox(absl::Duration timeout) {
  absl::MutexLock lock(&mu_);
  return mu_.AwaitWithTimeout(absl::Condition(
                                  +[](SessionWorker* w) ABSL_EXCLUSIVE_LOCKS_REQUIRED(w->mu_) {
                                    return w->mailbox_.empty() || w->draining_;
                                  },
                                  this),
                              timeout) &&
         mailbox_.empty();
}

void SessionWorker::RequestReset() {
  absl::MutexLock lock(&mu_);
  reset_requested_ = true;
  WakeLocked();
}

void SessionWorker::RequestScale(ScaleReference reference) {
  absl::MutexLock lock(&mu_);
  scale_requested_ = std::move(reference);
  WakeLocked();
}

bool SessionWorker::RequestAnchor(std::string anchor_id, double u, double v) {
  absl::MutexLock lock(&mu_);
  if (anchors_requested_.size() >= kMaxPendingAnchors) return false;
  anchors_requested_.push_back({std::move(anchor_id), u, v});
  WakeLocked();
  return true;
}

void SessionWorker::Drain(bool discard_pending) {
  absl::MutexLock lock(&mu_);
  draining_ = true;
  discard_pending_ = discard_pending_ || discard_pending;
  WakeLocked();
}

absl::StatusOr<SessionFrame> SessionWorker::Decode(const PendingFrame& frame) const {
  SessionFrame decoded;
  decoded.timestamp_s = frame.frame.timestamp_s();
  decoded.interlaced = frame.frame.interlaced();
  if (!frame.decoded.empty()) {  // a source the server opened: grey, or BGR
    if (frame.decoded.channels() == 3) {
      decoded.bgr = frame.decoded;
      cv::cvtColor(frame.decoded, decoded.gray, cv::COLOR_BGR2GRAY);
    } else {
      decoded.gray = frame.decoded;
      if (session_->wants_colour()) cv::cvtColor(frame.decoded, decoded.bgr, cv::COLOR_GRAY2BGR);
    }
    return decoded;
  }
  // Composites need the frame in colour: decode once to BGR and take the grey from it.
  if (session_->wants_colour()) {
    absl::StatusOr<cv::Mat> colour = FrameToImage(frame.frame, limits_, DecodeTarget::kBgr);
    if (!colour.ok()) return colour.status();
    decoded.bgr = *colour;
    cv::cvtColor(decoded.bgr, decoded.gray, cv::COLOR_BGR2GRAY);
    return decoded;
  }
  absl::StatusOr<cv::Mat> gray = FrameToImage(frame.frame, limits_, DecodeTarget::kGray);
  if (!gray.ok()) return gray.status();
  decoded.gray = *gray;
  return decoded;
}

v1::TrackResponse SessionWorker::Process(const PendingFrame& frame) {
  v1::TrackResponse response = FrameResponseHeader(config_, frame.frame_index, frame.frame);
  Stopwatch decode_watch;
  const absl::StatusOr<SessionFrame> decoded = Decode(frame);
  const int64_t decode_us = decode_watch.ElapsedMicros();
  if (!decoded.ok()) {
    metrics_->frames_rejected++;
    metrics_->CountRejection(ErrorField(decoded.status()));
    metrics_->CountOutcome("rejected", ErrorField(decoded.status()));
    FillFrameError(decoded.status(), &response);
    return response;
  }
  const SessionReport report = session_->Process(*decoded);
  seen_frames_.push_back(
      {report.tracking.sequence, frame.frame_index, frame.frame.client_sequence(), frame.frame.timestamp_s()});
  if (seen_frames_.size() > kSeenFrames) seen_frames_.pop_front();
  metrics_->frames_processed++;
  v1::StageTiming* decode = response.add_timings();
  decode->set_stage("decode");
  decode->set_micros(decode_us);
  FillResponse(report.tracking, config_.send_features, &response);
  AddRevisedPoses(report.tracking, &response);
  if (report.registered) {
    FillRegisterResponse(*report.registered, config_.outputs.depth_encoding, report.tracking.scale_is_metric,
                         &response);
  }
  if (report.map) FillMapResponse(*report.map, &response);
  return response;
}

void SessionWorker::CountProcessed(const PendingFrame& frame, const v1::TrackResponse& response) const {
  switch (response.state()) {
    case v1::TRACKING_STATE_REJECTED: break;  // counted where it was rejected
    case v1::TRACKING_STATE_DROPPED:
      metrics_->CountOutcome("dropped", response.drop_reason() == v1::DROP_REASON_BLURRED ? "blurred" : "no_motion");
      break;
    case v1::TRACKING_STATE_LOST: metrics_->CountOutcome("lost"); break;
    default: metrics_->CountOutcome(response.has_pose() ? "tracked" : "initializing"); break;
  }
  for (const v1::StageTiming& t : response.timings()) metrics_->ObserveStage(t.stage(), t.micros() * 1e-6);
  metrics_->ObserveFrameLatency(
      std::chrono::duration<double>(std::chrono::steady_clock::now() - frame.received).count());
}

void SessionWorker::AddRevisedPoses(const FrameReport& report, v1::TrackResponse* response) const {
  for (const RevisedPose& revised : report.revised_poses) {
    const auto seen = std::lower_bound(seen_frames_.begin(), seen_frames_.end(), revised.sequence,
                                       [](const SeenFrame& f, uint64_t sequence) { return f.sequence < sequence; });
    if (seen == seen_frames_.end() || seen->sequence != revised.sequence) continue;  // older than remembered
    v1::RevisedPose* out = response->add_revised_poses();
    out->set_frame_index(seen->frame_index);
    out->set_timestamp_s(seen->timestamp_s);
    out->set_client_sequence(seen->client_sequence);
    *out->mutable_world_from_cam() = ToProto(revised.world_from_cam);
  }
}

v1::TrackResponse SessionWorker::ApplyScale(const ScaleReference& reference) {
  const TrackingPipeline::ScaleOutcome outcome = session_->SetScale(reference);
  if (!outcome.applied && !outcome.pending) {
    const absl::Status status = PrefixField(outcome.status, "control.set_scale");
    metrics_->CountRejection(ErrorField(status));
    return ControlErrorResponse(config_, status);
  }
  v1::TrackResponse response = SessionResponse(config_);
  v1::ScaleSet* set = response.mutable_control()->mutable_scale_set();
  set->set_applied(outcome.applied);
  set->set_pending(outcome.pending);
  if (outcome.applied) {
    set->set_metres_per_unit(outcome.scale.metres_per_unit);
    set->set_support(static_cast<uint32_t>(outcome.scale.support));
    set->set_note(outcome.scale.description);
  } else {
    set->set_note(std::string(outcome.status.message()));
  }
  return response;
}

v1::TrackResponse SessionWorker::ApplyAnchor(const std::string& anchor_id, double u, double v) {
  const absl::StatusOr<AnchorHit> hit = session_->PlaceAnchor(anchor_id, u, v);
  if (!hit.ok()) {
    const absl::Status status = PrefixField(hit.status(), "control.place_anchor");
    metrics_->CountRejection(ErrorField(status));
    return ControlErrorResponse(config_, status);
  }
  v1::TrackResponse response = SessionResponse(config_);
  v1::AnchorPlaced* placed = response.mutable_control()->mutable_anchor_placed();
  placed->set_anchor_id(anchor_id);
  *placed->mutable_world_from_anchor() = ToProto(hit->world_from_anchor);
  response.set_note(hit->note);
  return response;
}

template <typename Step>
v1::TrackResponse SessionWorker::Guarded(absl::string_view field, v1::TrackResponse header, Step&& step) {
  v1::TrackResponse response;
  const absl::Status status = RunGuarded(field, [&] { response = step(); });
  if (status.ok()) return response;
  // The step threw: the client gets an INTERNAL error for it and the session goes on.
  metrics_->CountRejection("internal");
  if (field == "frame") {
    metrics_->frames_rejected++;
    metrics_->CountOutcome("rejected", "internal");
  }
  FillFrameError(status, &header);
  header.mutable_error()->set_field(std::string(field));
  if (field != "frame") header.clear_state();
  return header;
}

void SessionWorker::RunStep() {
  std::optional<PendingFrame> frame;
  bool reset = false, draining = false, discard = false;
  std::optional<ScaleReference> scale;
  std::vector<AnchorRequest> anchors;
  {
    absl::MutexLock lock(&mu_);
    reset = std::exchange(reset_requested_, false);
    scale = std::exchange(scale_requested_, std::nullopt);
    anchors.swap(anchors_requested_);
    frame = mailbox_.Take();
    draining = draining_;
    discard = discard_pending_;
    if (draining && !frame && !reset && !scale && anchors.empty()) finished_ = true;
  }
  if (reset) {
    sink_->Send(Guarded("control.reset", SessionResponse(config_), [&] {
      session_->Reset();
      v1::TrackResponse ack = SessionResponse(config_);
      ack.mutable_control()->mutable_reset();
      return ack;
    }));
  }
  if (scale) sink_->Send(Guarded("control.set_scale", SessionResponse(config_), [&] { return ApplyScale(*scale); }));
  for (const AnchorRequest& a : anchors) {
    sink_->Send(
        Guarded("control.place_anchor", SessionResponse(config_), [&] { return ApplyAnchor(a.anchor_id, a.u, a.v); }));
  }
  if (frame) {
    if (draining && discard) {
      v1::TrackResponse dropped =
          DroppedResponse(config_, frame->frame_index, frame->frame, v1::DROP_REASON_SHUTTING_DOWN);
      metrics_->CountDrop("shutting_down");
      sink_->Send(std::move(dropped));
    } else {
      v1::TrackResponse response = Guarded("frame", FrameResponseHeader(config_, frame->frame_index, frame->frame),
                                           [&] { return Process(*frame); });
      CountProcessed(*frame, response);
      sink_->Send(std::move(response));
    }
  }
  bool last = false;
  {
    absl::MutexLock lock(&mu_);
    last = finished_;
    if (!last) {
      // Another frame or control may be waiting: back of the queue, the other sessions first.
      scheduled_ = HasWorkLocked();
      if (scheduled_) executor_->Schedule(this);
    }
  }
  if (last) FinishSteps();
}

void SessionWorker::FinishSteps() {
  const std::shared_ptr<DoneSignal> done = done_;  // the worker may be gone once it is set
  sink_->OnWorkerDrained();
  absl::MutexLock lock(&done->mu);
  done->done = true;
}

}  // namespace marrt
