// Runs an Ingest stream: asks the server to open a source itself (v4l2, RTSP, a file, a
// GStreamer pipeline) and hands every response to a callback as it arrives.
#pragma once

#include <functional>
#include <memory>

#include <grpcpp/grpcpp.h>

#include "absl/status/status.h"
#include "marrt/v1/marrt.grpc.pb.h"

namespace marrt::client {

absl::Status IngestOverGrpc(std::shared_ptr<grpc::Channel> channel, const v1::IngestRequest& request,
                            const std::function<void(const v1::TrackResponse&)>& on_response);

}  // namespace marrt::client
