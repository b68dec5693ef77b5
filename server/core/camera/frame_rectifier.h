// Radial Rectifier (RaR, thesis 4.1.3 / 5.1), whole-frame form: removes lens distortion from
// every pixel with maps computed once per camera (cv::initUndistortRectifyMap) and applied per
// frame with cv::remap. O(w·h) per frame, against O(n) for undistorting only the n tracked
// points (point_rectifier.h, the tracking default); whole frames are for compositing and for
// stages that need a pinhole image. The output keeps the camera matrix K (no rescaling), so
// intrinsics stay valid with zero distortion.
#pragma once

#include <opencv2/core.hpp>

#include "absl/status/statusor.h"
#include "server/core/camera/camera_intrinsics.h"

namespace marrt {

class FrameRectifier {
 public:
  static absl::StatusOr<FrameRectifier> Create(const CameraIntrinsics& intrinsics);

  // `image` must have the camera's size (8-bit, 1 or 3 channels); bilinear interpolation.
  absl::StatusOr<cv::Mat> Undistort(const cv::Mat& image) const;

  // The camera of the undistorted frames: the same K, no distortion.
  CameraIntrinsics rectified_intrinsics() const;

 private:
  FrameRectifier() = default;
  CameraIntrinsics intrinsics_;
  cv::Mat map_x_, map_y_;  // fixed-point maps (CV_16SC2 + CV_16UC1) for fast remap
};

}  // namespace marrt
