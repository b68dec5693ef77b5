#include "server/core/camera/point_rectifier.h"

#include <opencv2/calib3d.hpp>

namespace marrt {

PointRectifier::PointRectifier(const CameraIntrinsics& intrinsics)
    : intrinsics_(intrinsics), distorted_(intrinsics.HasDistortion()) {
  k_ = cv::Mat(intrinsics.CvK());
  d_ = intrinsics.CvDistortion();
}

void PointRectifier::ToNormalized(const std::vector<cv::Point2f>& pixels,
                                  std::vector<Eigen::Vector2d>* normalized) const {
  normalized->resize(pixels.size());
  if (pixels.empty()) return;
  if (!distorted_) {
    for (size_t i = 0; i < pixels.size(); ++i) {
      (*normalized)[i] = intrinsics_.PixelToNormalized(Eigen::Vector2d(pixels[i].x, pixels[i].y));
    }
    return;
  }
  std::vector<cv::Point2f> out;
  cv::undistortPoints(pixels, out, k_, d_);
  for (size_t i = 0; i < out.size(); ++i) (*normalized)[i] = Eigen::Vector2d(out[i].x, out[i].y);
}

Eigen::Vector2d PointRectifier::ToNormalized(const cv::Point2f& pixel) const {
  std::vector<Eigen::Vector2d> out;
  ToNormalized(std::vector<cv::Point2f>{pixel}, &out);
  return out[0];
}

}  // namespace marrt
