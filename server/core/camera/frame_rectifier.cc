#include "server/core/camera/frame_rectifier.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "server/core/util/field_error.h"

namespace marrt {

absl::StatusOr<FrameRectifier> FrameRectifier::Create(const CameraIntrinsics& intrinsics) {
  if (absl::Status st = intrinsics.Check(); !st.ok()) return st;
  FrameRectifier r;
  r.intrinsics_ = intrinsics;
  const cv::Mat k(intrinsics.CvK());
  cv::initUndistortRectifyMap(k, intrinsics.CvDistortion(), cv::Mat(), k, cv::Size(intrinsics.width, intrinsics.height),
                              CV_16SC2, r.map_x_, r.map_y_);
  return r;
}

absl::StatusOr<cv::Mat> FrameRectifier::Undistort(const cv::Mat& image) const {
  if (image.cols != intrinsics_.width || image.rows != intrinsics_.height) {
    return InvalidField("image", absl::StrCat("is ", image.cols, "x", image.rows, " but the camera is ",
                                              intrinsics_.width, "x", intrinsics_.height));
  }
  if (image.depth() != CV_8U) return InvalidField("image", "must be 8-bit");
  cv::Mat out;
  cv::remap(image, out, map_x_, map_y_, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  return out;
}

CameraIntrinsics FrameRectifier::rectified_intrinsics() const {
  CameraIntrinsics out = intrinsics_;
  out.distortion.clear();
  return out;
}

}  // namespace marrt
