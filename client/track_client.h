// Drives one Track stream: opens the session, sends the source's frames (paced at --fps, or as
// fast as the server answers with --max-rate), and hands every response to a callback as it
// arrives. Writing runs on its own thread; responses are read on the caller's. A live source is
// read only when its frame is due, so the newest frame goes out (latest frame wins).
// The session id goes with every stream as `x-marrt-session` (session affinity behind a
// balancer); without --session the client picks a fresh random one. When the server drains (a
// DrainNotice) or the stream is cut with UNAVAILABLE, the client ends the stream, connects anew
// (a new connection, so a balancer picks a live server) and opens the session again, with the
// same source going on: the new session has a map and world frame of its own.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <grpcpp/grpcpp.h>

#include "absl/status/statusor.h"
#include "client/frame_encoder.h"
#include "client/frame_source.h"
#include "marrt/v1/marrt.grpc.pb.h"
#include "server/core/camera/camera_intrinsics.h"

namespace marrt::client {

struct TrackClientOptions {
  double fps = 30.0;
  // Send the next frame as soon as the previous one is answered, instead of pacing at fps.
  bool max_rate = false;
  FrameEncoderOptions encoder;
  std::string session_id;
  std::string camera_id = "cam0";
  bool send_features = false;
  // Ask the server to undistort whole frames (open.options.preprocess.undistort_frames).
  bool undistort_frames = false;
  // SCal: a metric reference sent with the open message (unset: the map keeps its own unit).
  std::optional<v1::ScaleReference> scale_reference;
  // The Register: depth maps and composited frames in the responses, virtual models, and a tap
  // (pixel u, v) that places the anchor "tap" once the server has a pose and a depth map
  // (or after ten posed frames without one); retried on the next posed frames if it misses.
  bool depth = false;
  bool composite = false;
  int composite_jpeg_quality = 0;  // 0: the server's default
  int map_every = 0;               // outputs.map every n-th frame (0: none)
  std::vector<v1::VirtualModel> models;
  std::optional<std::pair<double, double>> tap;
  // --open FILE: a SessionOpen (protobuf JSON) whose fields are merged over the flags' (so every
  // pipeline option is reachable without a flag of its own).
  std::optional<v1::SessionOpen> open_overrides;
  // Reconnects after a drain or an UNAVAILABLE end: tries in a row before giving up (0: none),
  // the first after reconnect_backoff_s, each later one after twice the wait before (at most 4 s).
  int reconnect_attempts = 5;
  double reconnect_backoff_s = 0.25;
  absl::Status Check() const;
};

struct StreamSummary {
  int frames_sent = 0;
  int frame_responses = 0;
  double wall_s = 0.0;
  std::string session_id;
  // Per frame answered, in the order of the answers: from the frame's write to its answer's
  // arrival, milliseconds.
  struct Latency {
    uint64_t client_sequence = 0;
    double ms = 0.0;
  };
  std::vector<Latency> latencies;
};

// A new channel to the server (marrt-client's Connect with the same flags): what reconnecting uses.
using ChannelFactory = std::function<absl::StatusOr<std::shared_ptr<grpc::Channel>>()>;

class TrackClient {
 public:
  // `reconnect` null: no reconnecting (as with reconnect_attempts 0).
  TrackClient(std::shared_ptr<grpc::Channel> channel, TrackClientOptions options, ChannelFactory reconnect = nullptr);

  // Blocks until the source ends or a stream fails for good. An error status is the stream's
  // final gRPC status (e.g. the server refused the open message) or a source error.
  // `on_event` (optional) hears about drains and reconnects, a line each.
  absl::StatusOr<StreamSummary> Run(FrameSource* source, const CameraIntrinsics& camera,
                                    const std::function<void(const v1::TrackResponse&)>& on_response,
                                    const std::function<void(const std::string&)>& on_event = nullptr);

 private:
  std::shared_ptr<grpc::Channel> channel_;
  TrackClientOptions options_;
  ChannelFactory reconnect_;
};

// A fresh session id, "c" and 16 random hex digits: unique across the replicas of a service.
std::string RandomSessionId();

// The open message for `camera` with the session settings of `options`.
v1::SessionOpen SessionOpenFor(const TrackClientOptions& options, const CameraIntrinsics& camera);

// A SessionOpen from protobuf JSON; a misspelled or unknown field is an error naming it.
absl::StatusOr<v1::SessionOpen> ReadSessionOpenJson(const std::string& path);

}  // namespace marrt::client
