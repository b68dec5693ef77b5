// Lens distortion for rendered frames. The renderer is an ideal pinhole camera; tests of
// undistortion (RaR, thesis 4.1.3) need frames with a known radial-tangential distortion. They
// are made by resampling a pinhole frame: each pixel of the distorted camera is undistorted
// (cv::initInverseRectificationMap, i.e. cv::undistortPoints per pixel) to the point of the
// pinhole frame it sees, and cv::remap reads it there (bilinear). The pinhole frame is rendered
// larger than the distorted camera so that every distorted pixel sees inside it (Create() checks).
// O(w·h) per frame after the maps are built once.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "absl/status/statusor.h"
#include "server/core/camera/camera_intrinsics.h"
#include "server/core/util/trajectory_io.h"
#include "tools/synth/synthetic_sequence.h"

namespace marrt::synth {

class LensDistorter {
 public:
  // `pinhole`: the camera of the rendered frames (no distortion). `distorted`: the camera to
  // imitate, with its own size, K and distortion. InvalidArgument when a pixel of `distorted`
  // sees outside the pinhole frame.
  static absl::StatusOr<LensDistorter> Create(const CameraIntrinsics& pinhole, const CameraIntrinsics& distorted);

  // `pinhole_image`: a frame of the pinhole camera (any 8-bit type); returns the distorted view.
  cv::Mat Apply(const cv::Mat& pinhole_image) const;

  const CameraIntrinsics& distorted_camera() const { return distorted_; }

 private:
  LensDistorter() = default;
  CameraIntrinsics distorted_;
  cv::Mat map_x_, map_y_;  // CV_32FC1: where each distorted pixel reads the pinhole frame
};

// A barrel lens of `width` x `height` (k1 -0.2, k2 0.05, small tangential terms; up to ~15 px of
// displacement at the corners of 320x240) with the focal length of `render` and its principal
// point at the image centre. Rendering at 1.25 times the size (SynthIntrinsics) covers it.
CameraIntrinsics BarrelLensCamera(const CameraIntrinsics& render, int width, int height);

// A rendered sequence seen through BarrelLensCamera: `render` is rendered as it is (its size
// 1.25 times `width` x `height`) and every frame distorted and converted to grey.
struct DistortedSequence {
  CameraIntrinsics camera;    // the distorted camera of the frames
  std::vector<cv::Mat> gray;  // CV_8UC1, camera.width x camera.height
  std::vector<double> timestamps_s;
  Trajectory ground_truth;  // world_from_cam of every frame (the lens does not move it)
};
absl::StatusOr<DistortedSequence> RenderDistortedSequence(const SynthOptions& render, int width, int height);

}  // namespace marrt::synth
