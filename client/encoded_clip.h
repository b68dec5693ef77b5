// A clip encoded once and replayed by many streams: marrt-load's sessions send the same JPEG
// bytes a camera would, without spending the client's cores on encoding (they are the server's
// cores too on one machine). The clip plays forth and back (a camera that sweeps and returns), so
// a stream of any length is one continuous camera path, and its ground truth, where the source
// has one, follows it frame by frame.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "client/frame_encoder.h"
#include "client/frame_source.h"
#include "marrt/v1/marrt.pb.h"
#include "server/core/camera/camera_intrinsics.h"
#include "server/core/util/trajectory_io.h"

namespace marrt::client {

class EncodedClip {
 public:
  // Reads every frame of `source` (a finite one, at most `max_frames`) and encodes it; the camera
  // is the source's own or `camera` when given. Errors: a live source, no frames, fewer than two,
  // a frame that does not encode, no camera.
  static absl::StatusOr<std::shared_ptr<const EncodedClip>> Encode(FrameSource* source, int max_frames,
                                                                   const FrameEncoderOptions& encoder,
                                                                   std::optional<CameraIntrinsics> camera);

  int size() const { return static_cast<int>(frames_.size()); }
  const CameraIntrinsics& camera() const { return camera_; }
  // Mean encoded bytes per frame.
  double mean_bytes() const;
  // The clip frame that stream frame `index` shows: 0, 1, …, n-1, n-2, …, 1, 0, 1, …
  int ClipIndex(int index) const;
  const std::shared_ptr<const v1::Frame>& frame(int clip_index) const { return frames_[clip_index]; }
  // The pose of stream frame `index`, timestamped index / fps; nullopt without ground truth.
  std::optional<StampedPose> GroundTruth(int index, double fps) const;
  bool has_ground_truth() const { return !poses_.empty(); }

 private:
  std::vector<std::shared_ptr<const v1::Frame>> frames_;
  std::vector<Rigid3d> poses_;  // world_from_cam per clip frame, empty without ground truth
  CameraIntrinsics camera_;
};

// `frames` stream frames of a clip, forth and back (a finite source; the ground truth is the
// clip's along that path).
class ClipSource final : public FrameSource {
 public:
  ClipSource(std::shared_ptr<const EncodedClip> clip, int frames, double fps)
      : clip_(std::move(clip)), frames_(frames), fps_(fps) {}

  absl::StatusOr<std::optional<SourceFrame>> Next() override;
  int size_hint() const override { return frames_; }
  std::string description() const override;
  std::optional<CameraIntrinsics> intrinsics() const override { return clip_->camera(); }
  std::optional<Trajectory> ground_truth() const override;

 private:
  std::shared_ptr<const EncodedClip> clip_;
  int frames_;
  double fps_;
  int next_ = 0;
};

}  // namespace marrt::client
