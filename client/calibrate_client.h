// Runs a Calibrate stream (CaCal on the server): sends the board configuration, then every frame
// of a source as lossless PNG, and returns the server's result — intrinsics, distortion, RMS,
// per-view errors, the rejected views with their reasons, and the result as OpenCV YAML.
#pragma once

#include <functional>
#include <memory>

#include <grpcpp/grpcpp.h>

#include "absl/status/statusor.h"
#include "client/frame_source.h"
#include "marrt/v1/marrt.grpc.pb.h"

namespace marrt::client {

absl::StatusOr<v1::CalibrateResponse> CalibrateOverGrpc(std::shared_ptr<grpc::Channel> channel,
                                                        const v1::CalibrationConfig& config, FrameSource* source,
                                                        const std::function<void(int frames_sent)>& on_progress);

}  // namespace marrt::client
