// Pipeline-core results -> marrt.v1 responses: transforms, states, headers, the frame's report
// and the Register's outputs, dropped and refused answers (see the header).
#include "server/service/response_proto.h"

#include <map>
#include <string>

#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"
#include "server/core/util/field_error.h"
#include "server/core/util/version.h"

namespace marrt {

v1::Transform ToProto(const Rigid3d& transform) {
  v1::Transform out;
  const Eigen::Quaterniond& q = transform.rotation;
  out.mutable_rotation()->set_w(q.w());
  out.mutable_rotation()->set_x(q.x());
  out.mutable_rotation()->set_y(q.y());
  out.mutable_rotation()->set_z(q.z());
  out.mutable_translation()->set_x(transform.translation.x());
  out.mutable_translation()->set_y(transform.translation.y());
  out.mutable_translation()->set_z(transform.translation.z());
  return out;
}

absl::StatusOr<Rigid3d> FromProto(const v1::Transform& transform, const std::string& field) {
  const auto& r = transform.rotation();
  const auto& t = transform.translation();
  const Eigen::Quaterniond q(r.w(), r.x(), r.y(), r.z());
  const Eigen::Vector3d v(t.x(), t.y(), t.z());
  if (!q.coeffs().allFinite() || !v.allFinite()) return InvalidField(field, "holds a non-finite number");
  if (q.norm() < 1e-9) return InvalidField(absl::StrCat(field, ".rotation"), "is a zero quaternion");
  return Rigid3d(q, v);
}

std::array<float, 16> OpenGlViewMatrix(const Rigid3d& cam_from_world) {
  Eigen::Matrix4d gl_from_cv = Eigen::Matrix4d::Identity();
  gl_from_cv(1, 1) = -1.0;
  gl_from_cv(2, 2) = -1.0;
  const Eigen::Matrix4d view = gl_from_cv * cam_from_world.Matrix4();
  std::array<float, 16> out;
  for (int c = 0; c < 4; ++c) {
    for (int r = 0; r < 4; ++r) out[c * 4 + r] = static_cast<float>(view(r, c));
  }
  return out;
}

v1::TrackingState ToProto(TrackingState state) {
  switch (state) {
    case TrackingState::kInitializing: return v1::TRACKING_STATE_INITIALIZING;
    case TrackingState::kTracking: return v1::TRACKING_STATE_TRACKING;
    case TrackingState::kLost: return v1::TRACKING_STATE_LOST;
    case TrackingState::kNewMap: return v1::TRACKING_STATE_NEW_MAP;
    case TrackingState::kRelocalized: return v1::TRACKING_STATE_RELOCALIZED;
    case TrackingState::kDropped: return v1::TRACKING_STATE_DROPPED;
    case TrackingState::kRotationOnly: return v1::TRACKING_STATE_ROTATION_ONLY;
  }
  return v1::TRACKING_STATE_UNSPECIFIED;
}

v1::TrackResponse SessionResponse(const SessionConfig& config) {
  v1::TrackResponse response;
  response.set_session_id(config.session_id);
  response.set_camera_id(config.camera_id);
  return response;
}

v1::TrackResponse SessionStartedResponse(const SessionConfig& config, bool created) {
  v1::TrackResponse response = SessionResponse(config);
  v1::SessionStarted* started = response.mutable_started();
  started->set_session_id(config.session_id);
  started->set_camera_id(config.camera_id);
  started->set_created(created);
  started->set_server_version(absl::StrCat(ProjectVersion(), " (git ", GitRevision(), ")"));
  return response;
}

v1::TrackResponse FrameResponseHeader(const SessionConfig& config, uint64_t frame_index, const v1::Frame& frame) {
  v1::TrackResponse response = SessionResponse(config);
  response.set_frame_index(frame_index);
  response.set_timestamp_s(frame.timestamp_s());
  response.set_client_sequence(frame.client_sequence());
  return response;
}

v1::TrackResponse DroppedResponse(const SessionConfig& config, uint64_t frame_index, const v1::Frame& frame,
                                  v1::DropReason reason) {
  v1::TrackResponse response = FrameResponseHeader(config, frame_index, frame);
  response.set_state(v1::TRACKING_STATE_DROPPED);
  response.set_drop_reason(reason);
  return response;
}

void FillResponse(const FrameReport& report, bool send_features, v1::TrackResponse* response) {
  response->set_state(ToProto(report.state));
  if (report.drop == DropCause::kBlurred) response->set_drop_reason(v1::DROP_REASON_BLURRED);
  if (report.drop == DropCause::kNoMotion) response->set_drop_reason(v1::DROP_REASON_NO_MOTION);
  // The loop closer's search notes stay in the server (they come on most keyframes); a closed
  // loop is said.
  std::string note = report.note;
  for (const std::string* more : {&report.scale_note, report.loop_closed ? &report.loop_note : nullptr}) {
    if (more != nullptr && !more->empty()) note = note.empty() ? *more : absl::StrCat(note, "; ", *more);
  }
  response->set_note(std::move(note));
  response->set_loop_closed(report.loop_closed);
  response->set_shot_boundary(report.shot_boundary);
  response->set_has_pose(report.has_pose);
  if (report.has_pose) {
    *response->mutable_world_from_cam() = ToProto(report.world_from_cam);
    for (float v : OpenGlViewMatrix(report.world_from_cam.Inverse())) response->add_view_matrix(v);
  }
  response->set_scale_is_metric(report.scale_is_metric);
  response->set_keyframe(report.keyframe);
  v1::Counts* counts = response->mutable_counts();
  counts->set_features(report.features);
  counts->set_tracked(report.tracked);
  counts->set_inliers(report.inliers);
  counts->set_map_points(report.map_points);
  counts->set_keyframes(report.keyframes);
  for (const StageTiming& t : report.timings.entries()) {
    v1::StageTiming* out = response->add_timings();
    out->set_stage(t.stage);
    out->set_micros(t.micros);
  }
  if (send_features) {
    for (const TrackedFeature& f : report.tracks) {
      v1::Feature* out = response->add_features();
      out->set_u(f.pixel.x);
      out->set_v(f.pixel.y);
      out->set_point_id(f.point_id);
    }
  }
}

void FillRegisterResponse(const RegisterReport& report, DepthEncoding encoding, bool metric,
                          v1::TrackResponse* response) {
  for (const ModelViewOutput& m : report.model_views) {
    v1::ModelView* out = response->add_model_views();
    out->set_model_id(m.model_id);
    for (float v : m.model_view) out->add_model_view(v);
    for (float v : m.projection) out->add_projection(v);
  }
  if (report.depth) {
    v1::DepthMap* depth = response->mutable_depth();
    depth->set_encoding(encoding == DepthEncoding::kFloat32 ? v1::DEPTH_ENCODING_FLOAT32_M
                                                            : v1::DEPTH_ENCODING_PNG16_MM);
    depth->set_width(static_cast<uint32_t>(report.depth_width));
    depth->set_height(static_cast<uint32_t>(report.depth_height));
    depth->set_data(*report.depth);
    depth->set_metric(metric);
  }
  if (report.composite_jpeg) {
    v1::EncodedImage* composite = response->mutable_composite();
    composite->set_encoding(v1::IMAGE_ENCODING_JPEG);
    composite->set_data(*report.composite_jpeg);
  }
  for (const StageTiming& t : report.timings.entries()) {
    v1::StageTiming* out = response->add_timings();
    out->set_stage(t.stage);
    out->set_micros(t.micros);
  }
  if (!report.note.empty()) {
    response->set_note(response->note().empty() ? report.note : absl::StrCat(response->note(), "; ", report.note));
  }
}

void FillMapResponse(const MapDelta& delta, v1::TrackResponse* response) {
  v1::MapUpdate* map = response->mutable_map();
  for (const MapKeyframeUpdate& k : delta.keyframes) {
    v1::MapKeyframe* out = map->add_keyframes();
    out->set_keyframe_id(k.id);
    *out->mutable_world_from_cam() = ToProto(k.world_from_cam);
  }
  for (uint64_t id : delta.removed_keyframes) map->add_removed_keyframe_ids(id);
  for (const MapPointUpdate& p : delta.points) {
    v1::MapPoint* out = map->add_points();
    out->set_point_id(p.id);
    out->mutable_position()->set_x(p.position_world.x());
    out->mutable_position()->set_y(p.position_world.y());
    out->mutable_position()->set_z(p.position_world.z());
    out->set_rgb(p.rgb);
    out->set_observations(static_cast<uint32_t>(p.observations));
  }
  for (uint64_t id : delta.removed_points) map->add_removed_point_ids(id);
  map->set_total_keyframes(static_cast<uint32_t>(delta.total_keyframes));
  map->set_total_points(static_cast<uint32_t>(delta.total_points));
  map->set_truncated(delta.truncated);
}

namespace {

// One id's newest mention in a chain of deltas: set to `value`, or removed.
template <typename Message>
struct Mention {
  bool removed = false;
  Message value;
};

template <typename Message, typename IdOf, typename Items, typename Removed>
std::map<uint64_t, Mention<Message>> Mentions(const Items& items, const Removed& removed, IdOf id_of) {
  std::map<uint64_t, Mention<Message>> out;
  for (uint64_t id : removed) out[id] = {true, Message()};
  for (const Message& m : items) out[id_of(m)] = {false, m};
  return out;
}

}  // namespace

void MergeMapUpdate(const v1::MapUpdate& older, v1::MapUpdate* newer) {
  auto point_id = [](const v1::MapPoint& p) { return p.point_id(); };
  auto keyframe_id = [](const v1::MapKeyframe& k) { return k.keyframe_id(); };
  auto points = Mentions<v1::MapPoint>(older.points(), older.removed_point_ids(), point_id);
  for (auto& [id, m] : Mentions<v1::MapPoint>(newer->points(), newer->removed_point_ids(), point_id)) {
    points[id] = std::move(m);
  }
  auto keyframes = Mentions<v1::MapKeyframe>(older.keyframes(), older.removed_keyframe_ids(), keyframe_id);
  for (auto& [id, m] : Mentions<v1::MapKeyframe>(newer->keyframes(), newer->removed_keyframe_ids(), keyframe_id)) {
    keyframes[id] = std::move(m);
  }
  newer->clear_points();
  newer->clear_removed_point_ids();
  newer->clear_keyframes();
  newer->clear_removed_keyframe_ids();
  for (auto& [id, m] : points) {
    if (m.removed) {
      newer->add_removed_point_ids(id);
    } else {
      *newer->add_points() = std::move(m.value);
    }
  }
  for (auto& [id, m] : keyframes) {
    if (m.removed) {
      newer->add_removed_keyframe_ids(id);
    } else {
      *newer->add_keyframes() = std::move(m.value);
    }
  }
}

void FillFrameError(const absl::Status& status, v1::TrackResponse* response) {
  response->set_state(v1::TRACKING_STATE_REJECTED);
  v1::FrameError* error = response->mutable_error();
  switch (status.code()) {
    case absl::StatusCode::kInvalidArgument: error->set_code(v1::ERROR_CODE_INVALID_ARGUMENT); break;
    case absl::StatusCode::kUnimplemented: error->set_code(v1::ERROR_CODE_UNIMPLEMENTED); break;
    case absl::StatusCode::kResourceExhausted: error->set_code(v1::ERROR_CODE_RESOURCE_EXHAUSTED); break;
    case absl::StatusCode::kFailedPrecondition: error->set_code(v1::ERROR_CODE_FAILED_PRECONDITION); break;
    default: error->set_code(v1::ERROR_CODE_INTERNAL); break;
  }
  // The field travels in its own member; the message says what is wrong with it.
  const std::string field = ErrorField(status);
  absl::string_view message = status.message();
  if (!field.empty()) absl::ConsumePrefix(&message, absl::StrCat(field, ": "));
  error->set_field(field);
  error->set_message(std::string(message));
}

v1::TrackResponse ControlErrorResponse(const SessionConfig& config, const absl::Status& status) {
  v1::TrackResponse response = SessionResponse(config);
  FillFrameError(status, &response);
  response.clear_state();
  return response;
}

}  // namespace marrt
