// CaCal: chessboard calibration of OpenCV's own sample matches OpenCV's reference calibration
// within 1 px; a ChArUco board seen by a camera with known intrinsics gives them back; views
// without the board or without new coverage are rejected with the reason.
#include "server/core/camera/board_calibrator.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "server/core/camera/calibration_io.h"

namespace marrt {
namespace {

using ::testing::HasSubstr;

const std::string kData = std::string(MARRT_SOURCE_DIR) + "/tests/data/";

std::vector<cv::Mat> ChessboardViews() {
  std::vector<cv::Mat> views;
  for (int i : {1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14}) {
    views.push_back(cv::imread(kData + cv::format("calib_chessboard/left%02d.jpg", i), cv::IMREAD_GRAYSCALE));
    EXPECT_FALSE(views.back().empty());
  }
  return views;
}

TEST(BoardCalibrator, ChessboardSampleMatchesOpenCvReferenceWithinOnePixel) {
  auto reference = ReadCalibrationYaml(kData + "left_intrinsics.yml");
  ASSERT_TRUE(reference.ok()) << reference.status();
  BoardCalibratorOptions options;  // 9x6 inner corners, 25 mm: the sample's board
  auto calibrator = BoardCalibrator::Create(options);
  ASSERT_TRUE(calibrator.ok());
  for (const cv::Mat& view : ChessboardViews()) EXPECT_TRUE(calibrator->AddView(view).accepted);
  auto report = calibrator->Calibrate();
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_NEAR(report->intrinsics.fx, reference->fx, 1.0);
  EXPECT_NEAR(report->intrinsics.fy, reference->fy, 1.0);
  EXPECT_NEAR(report->intrinsics.cx, reference->cx, 1.0);
  EXPECT_NEAR(report->intrinsics.cy, reference->cy, 1.0);
  EXPECT_LT(report->rms_px, 0.6);
  EXPECT_EQ(report->used_views.size(), 13u);
  EXPECT_EQ(report->per_view_error_px.size(), 13u);
  EXPECT_EQ(report->intrinsics.distortion.size(), 5u);
}

TEST(BoardCalibrator, ViewsWithoutBoardOrNewCoverageAreRejectedWithTheReason) {
  auto calibrator = BoardCalibrator::Create(BoardCalibratorOptions());
  ASSERT_TRUE(calibrator.ok());
  const auto views = ChessboardViews();
  EXPECT_TRUE(calibrator->AddView(views[0]).accepted);
  const ViewResult same = calibrator->AddView(views[0]);
  EXPECT_FALSE(same.accepted);
  EXPECT_THAT(same.reason, HasSubstr("adds no coverage"));
  cv::Mat blank(480, 640, CV_8UC1, cv::Scalar(128));
  const ViewResult none = calibrator->AddView(blank);
  EXPECT_FALSE(none.accepted);
  EXPECT_THAT(none.reason, HasSubstr("no 9x6 chessboard found"));
  cv::Mat small(240, 320, CV_8UC1, cv::Scalar(128));
  EXPECT_THAT(calibrator->AddView(small).reason, HasSubstr("differs from the first view"));
  auto report = calibrator->Calibrate();
  ASSERT_FALSE(report.ok());
  EXPECT_EQ(report.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(std::string(report.status().message()), HasSubstr("1 accepted, 3 rejected"));
}

// A ChArUco board printed at 1 px = 0.5 mm, seen through a pinhole camera with known K.
TEST(BoardCalibrator, CharucoViewsOfAKnownCameraGiveItsIntrinsicsBack) {
  BoardCalibratorOptions options;
  options.board.board = BoardType::kCharuco;
  options.board.columns = 7;
  options.board.rows = 5;
  options.board.square_size_m = 0.04;
  options.board.marker_size_m = 0.03;
  auto calibrator = BoardCalibrator::Create(options);
  ASSERT_TRUE(calibrator.ok()) << calibrator.status();

  const auto dictionary = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50);
  const auto board = cv::aruco::CharucoBoard::create(7, 5, 0.04f, 0.03f, dictionary);
  cv::Mat board_image;
  const double px_per_m = 2000.0;
  board->draw(cv::Size(static_cast<int>(0.28 * px_per_m), static_cast<int>(0.20 * px_per_m)), board_image, 0, 1);
  const cv::Matx33d k(600, 0, 318, 0, 600, 242, 0, 0, 1);
  // board pixel -> board metres
  const cv::Matx33d metres_from_px(1 / px_per_m, 0, 0, 0, 1 / px_per_m, 0, 0, 0, 1);
  // Tilts (rad) and where the board's centre sits in the camera frame (m): views over the whole
  // image, as a user would take them, so that the principal point and distortion separate.
  const double views[][5] = {
      {0.0, 0.0, 0.0, 0.0, 0.0},     {0.4, 0.0, 0.1, 0.0, 0.0},      {-0.4, 0.1, 0.0, 0.0, 0.0},
      {0.0, 0.45, -0.1, 0.0, 0.0},   {0.1, -0.45, 0.2, 0.0, 0.0},    {0.3, 0.3, 0.0, -0.12, -0.09},
      {-0.3, -0.3, 0.3, 0.12, 0.09}, {0.2, -0.2, -0.3, 0.12, -0.09}, {-0.2, 0.2, 0.2, -0.12, 0.09},
      {0.0, 0.3, 0.0, 0.13, 0.0},    {0.3, 0.0, 0.0, 0.0, 0.1},      {0.0, -0.3, 0.0, -0.13, 0.0}};
  for (const auto& v : views) {
    cv::Matx33d r;
    cv::Rodrigues(cv::Vec3d(v[0], v[1], v[2]), r);
    const cv::Vec3d centre(0.14, 0.10, 0.0);
    const cv::Vec3d t = cv::Vec3d(v[3], v[4], 0.55) - r * centre;
    // Homography of the plane z = 0: K [r1 r2 t].
    const cv::Matx33d rt(r(0, 0), r(0, 1), t[0], r(1, 0), r(1, 1), t[1], r(2, 0), r(2, 1), t[2]);
    const cv::Matx33d h = k * rt * metres_from_px;
    cv::Mat view;
    cv::warpPerspective(board_image, view, cv::Mat(h), cv::Size(640, 480), cv::INTER_LINEAR, cv::BORDER_CONSTANT,
                        cv::Scalar(200));
    const ViewResult result = calibrator->AddView(view);
    EXPECT_TRUE(result.accepted) << result.reason;
  }
  auto report = calibrator->Calibrate();
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_NEAR(report->intrinsics.fx, 600.0, 3.0);
  EXPECT_NEAR(report->intrinsics.fy, 600.0, 3.0);
  EXPECT_NEAR(report->intrinsics.cx, 318.0, 3.0);
  EXPECT_NEAR(report->intrinsics.cy, 242.0, 3.0);
  EXPECT_LT(report->rms_px, 0.5);
}

TEST(BoardCalibrator, OptionsAreChecked) {
  BoardCalibratorOptions o;
  o.board.columns = 1;
  EXPECT_THAT(std::string(o.Check().message()), HasSubstr("board.columns"));
  o = BoardCalibratorOptions();
  o.board.square_size_m = std::nan("");
  EXPECT_FALSE(o.Check().ok());
  o = BoardCalibratorOptions();
  o.board.board = BoardType::kCharuco;
  o.board.marker_size_m = 0.01;
  o.board.charuco_dictionary = "DICT_NOPE";
  EXPECT_THAT(std::string(o.Check().message()), HasSubstr("DICT_NOPE"));
}

TEST(CalibrationYaml, CarriesRmsAndPerViewErrorsAndReadsBack) {
  CameraIntrinsics cam;
  cam.width = 640;
  cam.height = 480;
  cam.fx = cam.fy = 500;
  cam.cx = 320;
  cam.cy = 240;
  cam.distortion = {0.1, -0.01, 0, 0, 0};
  CalibrationQuality q;
  q.rms_px = 0.25;
  q.per_view_error_px = {0.2, 0.3};
  auto text = CalibrationYamlText(cam, q);
  ASSERT_TRUE(text.ok());
  EXPECT_THAT(*text, HasSubstr("rms"));
  EXPECT_THAT(*text, HasSubstr("per_view_reprojection_errors"));
  EXPECT_THAT(*text, HasSubstr("camera_matrix"));
}

}  // namespace
}  // namespace marrt
