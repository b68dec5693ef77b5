// Camera Setup (thesis 4.1.1): the pinhole camera with OpenCV's radial-tangential distortion
// that every later module assumes. Intrinsics come from the session's open message or from a
// calibration file (camera/calibration_io.h); Check() names the first bad field.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "absl/status/status.h"

namespace marrt {

struct CameraIntrinsics {
  int width = 0;
  int height = 0;
  double fx = 0.0;
  double fy = 0.0;
  double cx = 0.0;
  double cy = 0.0;
  // OpenCV order: k1 k2 p1 p2 [k3 [k4 k5 k6]]; empty or all zero means none.
  std::vector<double> distortion;
  // Rolling shutter: the time from reading the top row to reading the bottom one, seconds
  // (0: a global shutter). At most kMaxReadoutS.
  double readout_s = 0.0;
  static constexpr double kMaxReadoutS = 0.25;

  absl::Status Check() const;

  bool HasDistortion() const;
  Eigen::Matrix3d K() const;
  cv::Matx33d CvK() const;
  cv::Mat CvDistortion() const;

  // The same camera for the image resized to `new_width` x `new_height` (pixel centres map onto
  // pixel centres; distortion, in normalised coordinates, is unchanged).
  CameraIntrinsics Resized(int new_width, int new_height) const;

  // Normalised undistorted image coordinates -> the pixel they are seen at, lens distortion
  // applied (OpenCV's radial-tangential / rational model, as cv::projectPoints).
  Eigen::Vector2d ProjectNormalized(const Eigen::Vector2d& xy) const;

  // Pixel -> normalised image plane (no distortion handling) and back.
  Eigen::Vector2d PixelToNormalized(const Eigen::Vector2d& px) const {
    return {(px.x() - cx) / fx, (px.y() - cy) / fy};
  }
  Eigen::Vector2d NormalizedToPixel(const Eigen::Vector2d& xy) const { return {fx * xy.x() + cx, fy * xy.y() + cy}; }
};

}  // namespace marrt
