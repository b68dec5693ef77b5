// The service edge, frame side (IFoCo at the wire): a marrt.v1 Frame -> pixels. A cheap check of
// sizes and headers against the session's camera and the server's limits runs on the reactor
// thread before a frame is queued; decoding or converting to 8-bit grey or BGR runs on the
// session's worker. Errors name the field ("frame.raw.data", "frame.encoded.encoding").
#pragma once

#include <opencv2/core.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "marrt/v1/marrt.pb.h"
#include "media/image_decoder.h"
#include "media/pixel_format.h"
#include "server/core/camera/camera_intrinsics.h"
#include "server/service/session_config_proto.h"

namespace marrt {

// Cheap checks of a frame against the session and the server's limits (sizes and headers only,
// no decoding).
absl::Status ValidateFrame(const v1::Frame& frame, const CameraIntrinsics& camera, const OpenLimits& limits);

// Decodes or converts the frame's pixels to 8-bit grey or BGR (the heavy part; on the worker
// thread).
absl::StatusOr<cv::Mat> FrameToImage(const v1::Frame& frame, const ImageLimits& limits, DecodeTarget target);

}  // namespace marrt
