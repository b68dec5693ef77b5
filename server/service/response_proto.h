// The service edge, response side: pipeline-core results -> marrt.v1 TrackResponse messages
// (pose, state, counts, timings, the Register's outputs), the headers every response carries,
// and the three shapes a frame's answer takes without a report: DROPPED with a reason, REJECTED
// with an error, and a control's error. Transforms convert here in both directions (the open's
// anchors and models read them too).
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "marrt/v1/marrt.pb.h"
#include "server/core/map/map_delta.h"
#include "server/core/pipeline/ar_register.h"
#include "server/core/pipeline/tracking_pipeline.h"
#include "server/core/register/depth_codec.h"
#include "server/core/util/rigid3.h"
#include "server/service/session_config_proto.h"

namespace marrt {

v1::Transform ToProto(const Rigid3d& transform);
absl::StatusOr<Rigid3d> FromProto(const v1::Transform& transform, const std::string& field);

// diag(1,-1,-1,1) * cam_from_world, column-major: the OpenGL view matrix.
std::array<float, 16> OpenGlViewMatrix(const Rigid3d& cam_from_world);

v1::TrackingState ToProto(TrackingState state);

// A response addressed to the session's camera (session and camera ids set).
v1::TrackResponse SessionResponse(const SessionConfig& config);
// The first response of a stream: the session (created by this stream, or joined) and the
// server version.
v1::TrackResponse SessionStartedResponse(const SessionConfig& config, bool created = true);
// The same, answering frame `frame_index`: its timestamp and client sequence echoed.
v1::TrackResponse FrameResponseHeader(const SessionConfig& config, uint64_t frame_index, const v1::Frame& frame);
// Frame `frame_index` answered DROPPED without being processed, with the reason (rate limited,
// superseded in the mailbox, shutting down).
v1::TrackResponse DroppedResponse(const SessionConfig& config, uint64_t frame_index, const v1::Frame& frame,
                                  v1::DropReason reason);

// Fills pose, state, counts, timings (and features if asked) of `response` from `report`.
void FillResponse(const FrameReport& report, bool send_features, v1::TrackResponse* response);
// Adds the Register's part: model views, depth map, composited frame, their timings and note.
void FillRegisterResponse(const RegisterReport& report, DepthEncoding encoding, bool metric,
                          v1::TrackResponse* response);

// Adds outputs.map's update (map/map_delta.h).
void FillMapResponse(const MapDelta& delta, v1::TrackResponse* response);
// `*newer` becomes the one delta equal to applying `older`, then `*newer`: for each id the newer
// mention (set or removed) wins; totals and truncation are the newer's.
void MergeMapUpdate(const v1::MapUpdate& older, v1::MapUpdate* newer);

// Sets state REJECTED and the error (code, field, message) from `status`.
void FillFrameError(const absl::Status& status, v1::TrackResponse* response);
// A control refused: addressed to the session, the error from `status`, no tracking state.
v1::TrackResponse ControlErrorResponse(const SessionConfig& config, const absl::Status& status);

}  // namespace marrt
