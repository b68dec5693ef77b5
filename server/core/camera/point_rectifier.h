// Radial Rectifier (RaR, thesis 4.1.3 / 5.1), feature-point form: maps distorted pixel
// coordinates to normalised, undistorted image coordinates. Undistorting only the tracked points
// is the tracking default because it costs O(n) for n features instead of O(w·h) for the frame.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "server/core/camera/camera_intrinsics.h"

namespace marrt {

class PointRectifier {
 public:
  explicit PointRectifier(const CameraIntrinsics& intrinsics);

  void ToNormalized(const std::vector<cv::Point2f>& pixels, std::vector<Eigen::Vector2d>* normalized) const;
  Eigen::Vector2d ToNormalized(const cv::Point2f& pixel) const;

  const CameraIntrinsics& intrinsics() const { return intrinsics_; }

 private:
  CameraIntrinsics intrinsics_;
  bool distorted_;
  cv::Mat k_, d_;
};

}  // namespace marrt
