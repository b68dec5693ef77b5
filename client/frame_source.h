// Where the client's frames come from: a folder of images (sorted by name), a video file
// (cv::VideoCapture), a synthetic scene rendered on the fly (`synthetic:SCENARIO`, the embedded
// default), or a GStreamer source given by the same URIs the server's Ingest accepts
// (v4l2:///dev/videoN, rtsp://, file://, http(s)://, testsrc:, gst:<pipeline>; see
// media/source_uri.h), captured through the server's own ingest library
// (media/gst_source.h, thesis 4.2.1 FraGra). Live GStreamer sources keep only their
// newest frame, so a client slower than its camera sends fresh frames, not a backlog. The client
// stays thin: it captures and sends; every vision step runs on the server.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include <opencv2/core.hpp>

#include "absl/status/statusor.h"
#include "marrt/v1/marrt.pb.h"
#include "server/core/camera/camera_intrinsics.h"
#include "server/core/util/trajectory_io.h"

namespace marrt::client {

struct SourceFrame {
  int index = 0;
  // Capture time if the source has one; otherwise the client uses index / fps.
  std::optional<double> timestamp_s;
  cv::Mat image;  // BGR8 or GRAY8
  // Already encoded (a clip encoded once and replayed, encoded_clip.h): sent as it is, with this
  // frame's timestamp and sequence; `image` is then empty.
  std::shared_ptr<const v1::Frame> encoded;
};

struct SourceOptions {
  // For synthetic sources.
  int frames = 120;
  int width = 640;
  int height = 480;
  uint64_t seed = 1;
  double noise_sigma = 0.0;
  double fps = 30.0;
  // Stop after this many frames (0: all).
  int max_frames = 0;
  // GStreamer sources: the longest wait for a frame, the first included (a live source may be
  // reconnecting meanwhile); past it Next() is an error naming the URI.
  double capture_timeout_s = 10.0;
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  // The next frame, nullopt at the end, or an error (a file that does not decode).
  virtual absl::StatusOr<std::optional<SourceFrame>> Next() = 0;
  // Frames expected in all (0 when unknown).
  virtual int size_hint() const = 0;
  // A live source (a camera, a stream) produces frames at its own pace whether or not they are
  // read, and Next() returns the newest: read it as late as possible. A finite source (files,
  // renderings) gives every frame in order.
  virtual bool live() const { return false; }
  virtual std::string description() const = 0;
  // Sources that know their camera (synthetic) say so.
  virtual std::optional<CameraIntrinsics> intrinsics() const { return std::nullopt; }
  // Sources with ground truth (synthetic) give it, world_from_cam with timestamps index / fps.
  virtual std::optional<Trajectory> ground_truth() const { return std::nullopt; }
};

// `spec`: a directory, a video file, `synthetic:orbit|handheld|forward|rotation`, or a source URI
// (a spec with one of media/source_uri.h's schemes). Errors name the spec.
absl::StatusOr<std::unique_ptr<FrameSource>> OpenFrameSource(const std::string& spec, const SourceOptions& options);

}  // namespace marrt::client
