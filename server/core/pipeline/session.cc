#include "server/core/pipeline/session.h"

#include "absl/strings/str_format.h"
#include "server/core/util/field_error.h"
#include "server/core/util/status_macros.h"

namespace marrt {

absl::StatusOr<std::unique_ptr<Session>> Session::Create(const CameraIntrinsics& camera, const SessionSetup& setup,
                                                         std::shared_ptr<SharedMap> shared_map, bool joins) {
  absl::StatusOr<std::unique_ptr<TrackingPipeline>> pipeline = TrackingPipeline::Create(camera, setup.pipeline);
  if (!pipeline.ok()) return pipeline.status();
  absl::StatusOr<std::unique_ptr<ArRegister>> ar_register =
      ArRegister::Create(camera, setup.register_options, setup.outputs, setup.anchors, setup.models);
  if (!ar_register.ok()) return ar_register.status();
  if (setup.map_output) MARRT_RETURN_IF_ERROR(PrefixField(setup.map_output->Check(), "outputs.map"));
  auto session = std::unique_ptr<Session>(new Session(camera, std::move(*pipeline), std::move(*ar_register),
                                                      setup.outputs.composite || setup.map_output.has_value(),
                                                      std::move(shared_map), joins));
  if (setup.map_output) session->map_delta_.emplace(*setup.map_output);
  return session;
}

Session::Session(const CameraIntrinsics& camera, std::unique_ptr<TrackingPipeline> pipeline,
                 std::unique_ptr<ArRegister> ar_register, bool wants_colour, std::shared_ptr<SharedMap> shared_map,
                 bool joins)
    : camera_(camera),
      pipeline_(std::move(pipeline)),
      register_(std::move(ar_register)),
      wants_colour_(wants_colour),
      shared_map_(std::move(shared_map)),
      waiting_to_join_(joins && shared_map_ != nullptr) {
  if (waiting_to_join_) {
    shared_map_->SetWaiting(true);
    pipeline_->ExpectSharedMap();
  }
}

Session::~Session() {
  if (waiting_to_join_) shared_map_->SetWaiting(false);
}

void Session::JoinBeforeFrame() {
  if (!waiting_to_join_) return;
  if (std::shared_ptr<const Map> map = shared_map_->Newer(&shared_version_)) pipeline_->JoinSharedMap(*map);
}

void Session::ShareAfterFrame(const FrameReport& report) {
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
    if (std::shared_ptr<const Map> map = pipeline_->SnapshotMap()) {
      shared_map_->Publish(std::move(map));
      frames_since_shared_ = 0;
    }
  }
}

SessionReport Session::Process(const SessionFrame& frame) {
  SessionReport report;
  JoinBeforeFrame();
  report.tracking = pipeline_->Process(frame.gray, frame.timestamp_s, frame.interlaced);
  ShareAfterFrame(report.tracking);
  if (report.tracking.state != TrackingState::kDropped) {
    report.registered = register_->Process(frame.bgr, frame.gray, report.tracking, pipeline_->PointsInView());
  }
  // On dropped frames too: a reset or a rescale between frames reaches a camera that stands still.
  if (map_delta_ && map_delta_->Due()) {
    std::optional<Rigid3d> cam_from_world;
    if (report.tracking.has_pose) cam_from_world = report.tracking.world_from_cam.Inverse();
    report.map = map_delta_->Update(pipeline_->map(), pipeline_->intrinsics(), cam_from_world, frame.bgr, frame.gray);
  }
  return report;
}

void Session::Reset() {
  pipeline_->Reset();
  register_->Reset();
  if (waiting_to_join_) {
    // Still a joiner: it waits for the session's map again, from the newest snapshot.
    pipeline_->ExpectSharedMap();
    shared_version_ = 0;
  }
}

TrackingPipeline::ScaleOutcome Session::SetScale(const ScaleReference& reference) {
  TrackingPipeline::ScaleOutcome outcome = pipeline_->SetScaleReference(reference);
  if (outcome.applied) register_->Rescale(outcome.scale.metres_per_unit);
  return outcome;
}

absl::StatusOr<AnchorHit> Session::PlaceAnchor(const std::string& anchor_id, double u, double v) {
  if (!(u >= 0.0 && v >= 0.0 && u < camera_.width && v < camera_.height)) {
    return InvalidField("u",
                        absl::StrFormat("(%g, %g) lies outside the %dx%d image", u, v, camera_.width, camera_.height));
  }
  return register_->PlaceAnchor(
      anchor_id, pipeline_->PixelToNormalized(cv::Point2f(static_cast<float>(u), static_cast<float>(v))));
}

}  // namespace marrt
