// The service edge: marrt.v1 messages <-> pipeline-core types. Validation of everything a
// client sends happens here, before any heavy work, with errors that name the field
// ("open.camera.fx", "frame.raw.data"). Fields whose module is not served yet are refused with
// UNIMPLEMENTED naming the field, never ignored.
#pragma once

#include <array>
#include <string>

#include <opencv2/core.hpp>

#include "absl/status/statusor.h"
#include "marrt/v1/marrt.pb.h"
#include "server/core/camera/camera_intrinsics.h"
#include "server/core/pipeline/ar_register.h"
#include "server/core/pipeline/pipeline_options.h"
#include "server/core/pipeline/tracking_pipeline.h"
#include "server/core/preprocess/pixel_format.h"
#include "server/core/util/rigid3.h"
#include "server/ingest/image_decoder.h"
#include "server/service/calibration_store.h"

namespace marrt {

struct SessionConfig {
  std::string session_id;
  std::string camera_id;
  CameraIntrinsics intrinsics;
  PipelineOptions pipeline;
  bool send_features = false;
  // The Register: what to send beyond the pose, and the virtual content.
  RegisterOptions register_options;
  RegisterOutputs outputs;
  std::vector<std::pair<std::string, Rigid3d>> anchors;
  std::vector<RegisterModel> models;
};

// What one open message may ask for: the server's flags, named in the errors. Checked before
// anything sized by the request is allocated.
struct OpenLimits {
  ImageLimits image;                  // the camera's size (--max-width, --max-height)
  int max_models = 16;                // --max-models
  int64_t max_mesh_bytes = 16 << 20;  // --max-mesh-mb: the mesh_data of one open together
  int64_t max_frame_bytes = 16 << 20;  // --max-frame-mb: one frame's encoded or raw pixels
  absl::Status Check() const;
};

// Validates the open message and maps it onto the session's configuration, starting from the
// server's defaults. `calibrations` resolves `open.calibration_name`.
absl::StatusOr<SessionConfig> SessionConfigFromProto(const v1::SessionOpen& open, const PipelineOptions& defaults,
                                                     const CalibrationStore& calibrations, const OpenLimits& limits);

// `open.options` (tracker, estimator, pre-processor, seed) applied over `*out`; errors name the
// field under "open.options". Depth options belong to the Register (SessionConfigFromProto).
absl::Status ApplyPipelineOptions(const v1::PipelineOptions& in, PipelineOptions* out);

// A metric reference (SCal) from the wire; `prefix` is where it sits ("open.scale_reference",
// "control.set_scale") and errors name the field under it
// ("open.scale_reference.camera_height.height_m", "control.set_scale.known_distance.pixel_a").
absl::StatusOr<ScaleReference> ScaleReferenceFromProto(const v1::ScaleReference& in, const CameraIntrinsics& camera,
                                                       absl::string_view prefix);

// Cheap checks of a frame against the session and the server's limits (sizes and headers only,
// no decoding).
absl::Status ValidateFrame(const v1::Frame& frame, const CameraIntrinsics& camera, const OpenLimits& limits);

// Decodes or converts the frame's pixels to 8-bit grey or BGR (the heavy part; on the worker
// thread).
absl::StatusOr<cv::Mat> FrameToImage(const v1::Frame& frame, const ImageLimits& limits, DecodeTarget target);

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

// Fills pose, state, counts, timings (and features if asked) of `response` from `report`.
void FillResponse(const FrameReport& report, bool send_features, v1::TrackResponse* response);
// Adds the Register's part: model views, depth map, composited frame, their timings and note.
void FillRegisterResponse(const RegisterReport& report, DepthEncoding encoding, bool metric, v1::TrackResponse* response);

// Sets state REJECTED and the error (code, field, message) from `status`.
void FillFrameError(const absl::Status& status, v1::TrackResponse* response);

}  // namespace marrt
