// The service edge, request side: a marrt.v1 open message -> the session's configuration
// (camera, pipeline options, the Register's outputs, anchors and models). Everything a client
// asks for is validated here, before any heavy work, with errors that name the field
// ("open.camera.fx", "open.models[0].mesh_data"). Fields whose module is not served yet are
// refused with UNIMPLEMENTED naming the field, never ignored.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "marrt/v1/marrt.pb.h"
#include "media/pixel_format.h"
#include "server/core/camera/camera_intrinsics.h"
#include "server/core/map/map_delta.h"
#include "server/core/pipeline/ar_register.h"
#include "server/core/pipeline/pipeline_options.h"
#include "server/core/util/rigid3.h"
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
  std::optional<MapDeltaOptions> map_output;  // outputs.map
};

// What one open message may ask for: the server's flags, named in the errors. Checked before
// anything sized by the request is allocated.
struct OpenLimits {
  ImageLimits image;                   // the camera's size (--max-width, --max-height)
  int max_models = 16;                 // --max-models
  int64_t max_mesh_bytes = 16 << 20;   // --max-mesh-mb: the mesh_data of one open together
  int64_t max_frame_bytes = 16 << 20;  // --max-frame-mb: one frame's encoded or raw pixels
  absl::Status Check() const;
};

// A session or camera id: at most kMaxIdNameBytes (128) letters, digits and . _ : - (ids go into logs and metrics);
// INVALID_ARGUMENT naming `field` otherwise.
constexpr size_t kMaxIdNameBytes = 128;
absl::Status CheckIdName(absl::string_view field, absl::string_view id);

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

}  // namespace marrt
