#include "server/service/session_worker.h"

#include <algorithm>
#include <utility>

#include <opencv2/imgproc.hpp>

#include "absl/strings/str_format.h"

#include "server/core/util/field_error.h"
#include "server/core/util/timing.h"
#include "server/service/reaction_guard.h"

namespace marrt {

absl::StatusOr<std::unique_ptr<SessionWorker>> SessionWorker::Create(SessionConfig config, ImageLimits limits,
                                                                     ServiceMetrics* metrics, ResponseSink* sink,
                                                                     std::shared_ptr<SharedMap> shared_map, bool joins) {
  absl::StatusOr<std::unique_ptr<TrackingPipeline>> pipeline = TrackingPipeline::Create(config.intrinsics, config.pipeline);
  if (!pipeline.ok()) return pipeline.status();
  absl::StatusOr<std::unique_ptr<ArRegister>> ar_register =
      ArRegister::Create(config.intrinsics, config.register_options, config.outputs, config.anchors, config.models);
  if (!ar_register.ok()) {
    if (absl::IsFailedPrecondition(ar_register.status())) {
      return FieldError(absl::StatusCode::kFailedPrecondition, "open.outputs.composite", ar_register.status().message());
    }
    return PrefixField(ar_register.status(), "open");
  }
  return std::make_unique<SessionWorker>(std::move(config), std::move(*pipeline), std::move(*ar_register), limits,
                                         metrics, sink, std::move(shared_map), joins);
}

SessionWorker::SessionWorker(SessionConfig config, std::unique_ptr<TrackingPipeline> pipeline,
                             std::unique_ptr<ArRegister> ar_register, ImageLimits limits, ServiceMetrics* metrics,
                             ResponseSink* sink, std::shared_ptr<SharedMap> shared_map, bool joins)
    : config_(std::move(config)),
      pipeline_(std::move(pipeline)),
      register_(std::move(ar_register)),
      shared_map_(std::move(shared_map)),
      waiting_to_join_(joins && shared_map_ != nullptr),
      limits_(limits),
      metrics_(metrics),
      sink_(sink) {
  if (waiting_to_join_) {
    shared_map_->SetWaiting(true);
    pipeline_->ExpectSharedMap();
  }
  thread_ = std::thread([this] { Run(); });
}

void SessionWorker::JoinBeforeFrame() {
  if (!waiting_to_join_) return;
  if (std::shared_ptr<const ArchivedMap> map = shared_map_->Newer(&shared_version_)) pipeline_->JoinSharedMap(*map);
}

void SessionWorker::ShareAfterFrame(const FrameReport& report) {
  if (shared_map_ == nullptr) return;
  if (waiting_to_join_) {
    if (report.has_pose && !pipeline_->joining()) {
      waiting_to_join_ = false;  // joined: from now on in the session's world frame
      shared_map_->SetWaiting(false);
    }
    return;
  }
  // A camera that has its own map (the creator, or a joiner that has joined) shares it with
  // cameras that wait: after keyframes, and at least every 30 frames.
  ++frames_since_shared_;
  if (report.has_pose && shared_map_->Wanted() && (report.keyframe || frames_since_shared_ >= 30)) {
    if (std::shared_ptr<const ArchivedMap> map = pipeline_->SnapshotMap()) {
      shared_map_->Publish(std::move(map));
      frames_since_shared_ = 0;
    }
  }
}

SessionWorker::~SessionWorker() {
  Drain(/*discard_pending=*/true);
  Join();
  if (waiting_to_join_) shared_map_->SetWaiting(false);
}

void SessionWorker::Join() {
  if (thread_.joinable()) thread_.join();
}

std::optional<PendingFrame> SessionWorker::Offer(PendingFrame frame) {
  absl::MutexLock lock(&mu_);
  return mailbox_.Put(std::move(frame));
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
}

void SessionWorker::RequestScale(ScaleReference reference) {
  absl::MutexLock lock(&mu_);
  scale_requested_ = std::move(reference);
}

bool SessionWorker::RequestAnchor(std::string anchor_id, double u, double v) {
  absl::MutexLock lock(&mu_);
  if (anchors_requested_.size() >= kMaxPendingAnchors) return false;
  anchors_requested_.push_back({std::move(anchor_id), u, v});
  return true;
}

void SessionWorker::Drain(bool discard_pending) {
  absl::MutexLock lock(&mu_);
  draining_ = true;
  discard_pending_ = discard_pending_ || discard_pending;
}

v1::TrackResponse SessionWorker::Process(const PendingFrame& frame) {
  v1::TrackResponse response = FrameResponseHeader(config_, frame.frame_index, frame.frame);
  Stopwatch decode_watch;
  // Composites need the frame in colour: decode once to BGR and take the grey from it.
  cv::Mat bgr;
  absl::StatusOr<cv::Mat> gray = absl::UnknownError("not decoded");
  if (config_.outputs.composite) {
    absl::StatusOr<cv::Mat> colour = FrameToImage(frame.frame, limits_, DecodeTarget::kBgr);
    if (colour.ok()) {
      bgr = *colour;
      cv::Mat g;
      cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
      gray = g;
    } else {
      gray = colour.status();
    }
  } else {
    gray = FrameToImage(frame.frame, limits_, DecodeTarget::kGray);
  }
  const int64_t decode_us = decode_watch.ElapsedMicros();
  if (!gray.ok()) {
    metrics_->frames_rejected++;
    metrics_->CountRejection(ErrorField(gray.status()));
    metrics_->CountOutcome("rejected", ErrorField(gray.status()));
    FillFrameError(gray.status(), &response);
    return response;
  }
  JoinBeforeFrame();
  FrameReport report = pipeline_->Process(*gray, frame.frame.timestamp_s(), frame.frame.interlaced());
  seen_frames_.push_back({report.sequence, frame.frame_index, frame.frame.client_sequence(), frame.frame.timestamp_s()});
  if (seen_frames_.size() > kSeenFrames) seen_frames_.pop_front();
  ShareAfterFrame(report);
  metrics_->frames_processed++;
  v1::StageTiming* decode = response.add_timings();
  decode->set_stage("decode");
  decode->set_micros(decode_us);
  FillResponse(report, config_.send_features, &response);
  AddRevisedPoses(report, &response);
  if (report.state != TrackingState::kDropped) {
    const RegisterReport registered = register_->Process(bgr, *gray, report, pipeline_->PointsInView());
    FillRegisterResponse(registered, config_.outputs.depth_encoding, report.scale_is_metric, &response);
  }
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
  const TrackingPipeline::ScaleOutcome outcome = pipeline_->SetScaleReference(reference);
  v1::TrackResponse response = SessionResponse(config_);
  if (!outcome.applied && !outcome.pending) {
    const absl::Status status = PrefixField(outcome.status, "control.set_scale");
    metrics_->CountRejection(ErrorField(status));
    FillFrameError(status, &response);
    response.clear_state();
    return response;
  }
  v1::ScaleSet* set = response.mutable_control()->mutable_scale_set();
  set->set_applied(outcome.applied);
  set->set_pending(outcome.pending);
  if (outcome.applied) {
    register_->Rescale(outcome.scale.metres_per_unit);
    set->set_metres_per_unit(outcome.scale.metres_per_unit);
    set->set_support(static_cast<uint32_t>(outcome.scale.support));
    set->set_note(outcome.scale.description);
  } else {
    set->set_note(std::string(outcome.status.message()));
  }
  return response;
}

v1::TrackResponse SessionWorker::ApplyAnchor(const std::string& anchor_id, double u, double v) {
  v1::TrackResponse response = SessionResponse(config_);
  absl::StatusOr<AnchorHit> hit = absl::UnknownError("unset");
  if (!(u >= 0.0 && v >= 0.0 && u < config_.intrinsics.width && v < config_.intrinsics.height)) {
    hit = InvalidField("u", absl::StrFormat("(%g, %g) lies outside the %dx%d image", u, v, config_.intrinsics.width,
                                            config_.intrinsics.height));
  } else {
    hit = register_->PlaceAnchor(
        anchor_id, pipeline_->PixelToNormalized(cv::Point2f(static_cast<float>(u), static_cast<float>(v))));
  }
  if (!hit.ok()) {
    const absl::Status status = PrefixField(hit.status(), "control.place_anchor");
    metrics_->CountRejection(ErrorField(status));
    FillFrameError(status, &response);
    response.clear_state();
    return response;
  }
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

void SessionWorker::Run() {
  for (;;) {
    std::optional<PendingFrame> frame;
    bool reset = false, draining = false, discard = false;
    std::optional<ScaleReference> scale;
    std::vector<AnchorRequest> anchors;
    {
      absl::MutexLock lock(&mu_);
      mu_.Await(absl::Condition(
          +[](SessionWorker* w) ABSL_EXCLUSIVE_LOCKS_REQUIRED(w->mu_) {
            return !w->mailbox_.empty() || w->reset_requested_ || w->scale_requested_.has_value() ||
                   !w->anchors_requested_.empty() || w->draining_;
          },
          this));
      reset = std::exchange(reset_requested_, false);
      scale = std::exchange(scale_requested_, std::nullopt);
      anchors.swap(anchors_requested_);
      frame = mailbox_.Take();
      draining = draining_;
      discard = discard_pending_;
    }
    if (reset) {
      sink_->Send(Guarded("control.reset", SessionResponse(config_), [&] {
        pipeline_->Reset();
        register_->Reset();
        v1::TrackResponse ack = SessionResponse(config_);
        ack.mutable_control()->mutable_reset();
        return ack;
      }));
    }
    if (scale) sink_->Send(Guarded("control.set_scale", SessionResponse(config_), [&] { return ApplyScale(*scale); }));
    for (const AnchorRequest& a : anchors) {
      sink_->Send(Guarded("control.place_anchor", SessionResponse(config_),
                          [&] { return ApplyAnchor(a.anchor_id, a.u, a.v); }));
    }
    if (frame) {
      if (draining && discard) {
        v1::TrackResponse dropped = FrameResponseHeader(config_, frame->frame_index, frame->frame);
        dropped.set_state(v1::TRACKING_STATE_DROPPED);
        dropped.set_drop_reason(v1::DROP_REASON_SHUTTING_DOWN);
        metrics_->CountDrop("shutting_down");
        sink_->Send(std::move(dropped));
      } else {
        v1::TrackResponse response = Guarded("frame", FrameResponseHeader(config_, frame->frame_index, frame->frame),
                                             [&] { return Process(*frame); });
        CountProcessed(*frame, response);
        sink_->Send(std::move(response));
      }
      continue;  // look again: another frame may be waiting
    }
    if (draining) break;
  }
  sink_->OnWorkerDrained();
}

}  // namespace marrt
