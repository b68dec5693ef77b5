// A session's worker: runs one camera stream's core Session (pipeline/session.h) off the gRPC
// threads, so that reactions never block, as steps on the server's tracking pool
// (tracking_executor.h: one frame, or the controls waiting, a step; the worker is queued while it
// has work). Frames reach it through a one-slot, latest-frame-wins mailbox: a frame that arrives
// while an older one is still waiting replaces it, and the replaced frame is answered DROPPED
// (SUPERSEDED) by the caller. Decoding happens here too, since it is heavy, and so does the wire:
// the Session's reports become TrackResponses here.
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "marrt/v1/marrt.pb.h"
#include "media/pixel_format.h"
#include "server/core/map/shared_map.h"
#include "server/core/pipeline/session.h"
#include "server/core/util/latest_mailbox.h"
#include "server/service/service_metrics.h"
#include "server/service/session_config_proto.h"
#include "server/service/tracking_executor.h"

namespace marrt {

// Where the worker's responses go (the stream's reactor). Called from the tracking pool's threads,
// one call at a time.
class ResponseSink {
 public:
  virtual ~ResponseSink() = default;
  virtual void Send(v1::TrackResponse response) = 0;
  // Called once, as the worker's last act, after Drain().
  virtual void OnWorkerDrained() = 0;
};

struct PendingFrame {
  uint64_t frame_index = 0;
  // The frame as the client sent it; for a source the server opened (Ingest), only its stamps
  // (timestamp_s, client_sequence), the pixels being in `decoded`.
  v1::Frame frame;
  cv::Mat decoded;  // 8-bit grey or BGR of the session's size, already decoded; empty: decode `frame`
  std::chrono::steady_clock::time_point received = std::chrono::steady_clock::now();
};

class SessionWorker : private ExecutorTask {
 public:
  // Builds the session's core Session from `config`; its steps run on `executor` (the server's
  // pool, not null, which must outlive the worker).
  // Errors: the pipeline's options, or FailedPrecondition "open.outputs.composite: ..." when
  // composites are asked for and no OpenGL ES context can be had.
  // `shared_map`: the session's (SessionRegistry); the camera that created the session publishes
  // its map there while another waits to join, a camera that `joins` relocalises into it.
  static absl::StatusOr<std::unique_ptr<SessionWorker>> Create(SessionConfig config, ImageLimits limits,
                                                               ServiceMetrics* metrics, ResponseSink* sink,
                                                               TrackingExecutor* executor,
                                                               std::shared_ptr<SharedMap> shared_map = nullptr,
                                                               bool joins = false);
  SessionWorker(SessionConfig config, std::unique_ptr<Session> session, ImageLimits limits, ServiceMetrics* metrics,
                ResponseSink* sink, TrackingExecutor* executor);
  ~SessionWorker() override;
  SessionWorker(const SessionWorker&) = delete;
  SessionWorker& operator=(const SessionWorker&) = delete;

  // Latest frame wins: returns the waiting frame this one displaced, if any.
  std::optional<PendingFrame> Offer(PendingFrame frame);

  // Waits until no frame is waiting in the mailbox (the worker took it) or `timeout` passes;
  // true if the mailbox is empty. Sources that must not lose frames (files) call it before Offer.
  bool WaitForEmptyMailbox(absl::Duration timeout);

  // Resets the pipeline before the next frame; acknowledged with a control response.
  void RequestReset();

  // SCal: judges the reference on the last frame answered with a pose, on the worker thread and
  // before the next frame; answered with ControlResult.scale_set (applied or pending) or, when
  // it cannot hold, an error naming the field under `control.set_scale`.
  void RequestScale(ScaleReference reference);

  // Anchors: hit-tests the pixel on the last frame answered with a pose, on the worker thread and
  // before the next frame; answered with ControlResult.anchor_placed or an error under
  // `control.place_anchor`. False (nothing queued) when kMaxPendingAnchors already wait.
  bool RequestAnchor(std::string anchor_id, double u, double v);
  static constexpr size_t kMaxPendingAnchors = 16;

  // Stops after the frame in progress. The waiting frame, if any, is processed first unless
  // `discard_pending`, in which case it is answered DROPPED (SHUTTING_DOWN). Then
  // sink->OnWorkerDrained() is called, as the worker's last step.
  void Drain(bool discard_pending);

  // Waits for the last step to end (after Drain): then nothing runs the worker any more.
  void Join();

  const SessionConfig& config() const { return config_; }

 private:
  // One step on the pool: the controls waiting and at most one frame; queued again while more
  // waits; after Drain, the last step calls the sink's OnWorkerDrained.
  void RunStep() override;
  // Queues the worker on the pool unless it is queued (or running) already, or finished.
  void WakeLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  bool HasWorkLocked() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void FinishSteps();
  // Runs one step of the worker (a frame, a control); if it throws, the answer is `header` with
  // an INTERNAL error naming `field`, and the session goes on.
  template <typename Step>
  v1::TrackResponse Guarded(absl::string_view field, v1::TrackResponse header, Step&& step);
  v1::TrackResponse Process(const PendingFrame& frame);
  // The frame's pixels as the Session takes them (decoded here unless the source decoded them).
  absl::StatusOr<SessionFrame> Decode(const PendingFrame& frame) const;
  v1::TrackResponse ApplyScale(const ScaleReference& reference);
  v1::TrackResponse ApplyAnchor(const std::string& anchor_id, double u, double v);
  // The pipeline's revised poses, named by the stream's frame index (the frames the pipeline saw
  // recently are remembered by their FrameReport::sequence).
  void AddRevisedPoses(const FrameReport& report, v1::TrackResponse* response) const;
  // The frame's outcome, stage timings and latency into the service's metrics.
  void CountProcessed(const PendingFrame& frame, const v1::TrackResponse& response) const;

  const SessionConfig config_;
  std::unique_ptr<Session> session_;
  struct SeenFrame {
    uint64_t sequence = 0, frame_index = 0, client_sequence = 0;
    double timestamp_s = 0.0;
  };
  // The newest kSeenFrames, oldest first: as many as the pipeline re-expresses when the map's
  // unit changes (PipelineOptions::max_reexpressed_poses by default).
  std::deque<SeenFrame> seen_frames_;
  static constexpr size_t kSeenFrames = 2048;
  const ImageLimits limits_;
  ServiceMetrics* const metrics_;
  ResponseSink* const sink_;

  absl::Mutex mu_;
  LatestMailbox<PendingFrame> mailbox_ ABSL_GUARDED_BY(mu_);
  bool reset_requested_ ABSL_GUARDED_BY(mu_) = false;
  std::optional<ScaleReference> scale_requested_ ABSL_GUARDED_BY(mu_);
  struct AnchorRequest {
    std::string anchor_id;
    double u = 0.0, v = 0.0;
  };
  std::vector<AnchorRequest> anchors_requested_ ABSL_GUARDED_BY(mu_);
  bool draining_ ABSL_GUARDED_BY(mu_) = false;
  bool discard_pending_ ABSL_GUARDED_BY(mu_) = false;
  bool scheduled_ ABSL_GUARDED_BY(mu_) = false;  // queued on the pool, or running a step
  bool finished_ ABSL_GUARDED_BY(mu_) = false;   // the last step has begun: never queued again

  // Join's signal, shared with the last step so that setting it touches nothing of the worker
  // (which Join's caller may destroy at once).
  struct DoneSignal {
    absl::Mutex mu;
    bool done ABSL_GUARDED_BY(mu) = false;
  };
  const std::shared_ptr<DoneSignal> done_ = std::make_shared<DoneSignal>();
  TrackingExecutor* const executor_;
};

}  // namespace marrt
