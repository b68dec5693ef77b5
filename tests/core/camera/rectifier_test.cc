// RaR: whole-frame undistortion equals OpenCV's cv::undistort, and feature-point undistortion
// equals cv::undistortPoints — on the real calibration of OpenCV's left camera, whose radial
// distortion is strong (k1 = -0.27).
#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>

#include "server/core/camera/calibration_io.h"
#include "server/core/camera/frame_rectifier.h"
#include "server/core/camera/point_rectifier.h"

namespace marrt {
namespace {

const std::string kData = std::string(MARRT_SOURCE_DIR) + "/tests/data/";

TEST(FrameRectifier, MatchesOpenCvUndistort) {
  auto cam = ReadCalibrationYaml(kData + "left_intrinsics.yml");
  ASSERT_TRUE(cam.ok()) << cam.status();
  const cv::Mat view = cv::imread(kData + "calib_chessboard/left01.jpg", cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(view.empty());
  auto rectifier = FrameRectifier::Create(*cam);
  ASSERT_TRUE(rectifier.ok());
  auto ours = rectifier->Undistort(view);
  ASSERT_TRUE(ours.ok());
  cv::Mat reference;
  cv::undistort(view, reference, cv::Mat(cam->CvK()), cam->CvDistortion());
  // Fixed-point maps interpolate with 1/32-pixel weights: at most a grey level or two apart.
  cv::Mat diff;
  cv::absdiff(*ours, reference, diff);
  EXPECT_LE(cv::mean(diff)[0], 0.5);
  EXPECT_GT(cv::norm(view, *ours, cv::NORM_L1), 0.0) << "nothing was undistorted";
  EXPECT_TRUE(rectifier->rectified_intrinsics().distortion.empty());
  EXPECT_FALSE(rectifier->Undistort(cv::Mat(10, 10, CV_8UC1)).ok());
}

TEST(PointRectifier, MatchesOpenCvUndistortPoints) {
  auto cam = ReadCalibrationYaml(kData + "left_intrinsics.yml");
  ASSERT_TRUE(cam.ok());
  std::vector<cv::Point2f> pixels;
  for (int y = 10; y < 480; y += 47) {
    for (int x = 10; x < 640; x += 53) pixels.emplace_back(static_cast<float>(x), static_cast<float>(y));
  }
  std::vector<Eigen::Vector2d> ours;
  PointRectifier(*cam).ToNormalized(pixels, &ours);
  std::vector<cv::Point2f> reference;
  cv::undistortPoints(pixels, reference, cv::Mat(cam->CvK()), cam->CvDistortion());
  ASSERT_EQ(ours.size(), reference.size());
  for (size_t i = 0; i < ours.size(); ++i) {
    EXPECT_NEAR(ours[i].x(), reference[i].x, 1e-6);
    EXPECT_NEAR(ours[i].y(), reference[i].y, 1e-6);
  }
  // Without distortion the mapping is exactly (u - cx) / fx.
  CameraIntrinsics pinhole = *cam;
  pinhole.distortion.clear();
  const Eigen::Vector2d xy = PointRectifier(pinhole).ToNormalized(cv::Point2f(100.f, 200.f));
  EXPECT_NEAR(xy.x(), (100.0 - pinhole.cx) / pinhole.fx, 1e-12);
  EXPECT_NEAR(xy.y(), (200.0 - pinhole.cy) / pinhole.fy, 1e-12);
}

}  // namespace
}  // namespace marrt
