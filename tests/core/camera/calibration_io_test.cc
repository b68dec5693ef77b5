// Pins the calibration reader and writer on OpenCV's own reference calibration of its chessboard
// sample (tests/data/left_intrinsics.yml), the round trip, and errors that name the problem.
#include "server/core/camera/calibration_io.h"

#include <fstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace marrt {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

const std::string kLeftIntrinsics = std::string(MARRT_SOURCE_DIR) + "/tests/data/left_intrinsics.yml";

std::string TempPath(const std::string& suffix) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return ::testing::TempDir() + "/" + info->test_suite_name() + "_" + info->name() + suffix;
}

std::string WriteText(const std::string& text) {
  const std::string path = TempPath(".yml");
  std::ofstream(path) << text;
  return path;
}

// An OpenCV YAML calibration with the given camera_matrix data and size lines.
std::string CalibrationYaml(const std::string& k_data, const std::string& d_data = "-0.1, 0.01, 0., 0., 0.",
                            const std::string& size = "image_width: 640\nimage_height: 480\n") {
  return "%YAML:1.0\n---\n" + size + "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ " +
         k_data +
         " ]\n"
         "distortion_coefficients: !!opencv-matrix\n   rows: 5\n   cols: 1\n   dt: d\n   data: [ " +
         d_data + " ]\n";
}

constexpr const char* kGoodK = "500., 0., 320., 0., 500., 240., 0., 0., 1.";

TEST(ReadCalibrationYaml, ReadsOpenCvsReferenceCalibrationOfItsChessboardSample) {
  absl::StatusOr<CameraIntrinsics> cam = ReadCalibrationYaml(kLeftIntrinsics);
  ASSERT_TRUE(cam.ok()) << cam.status();
  EXPECT_EQ(cam->width, 640);
  EXPECT_EQ(cam->height, 480);
  EXPECT_NEAR(cam->fx, 535.92, 0.01);
  EXPECT_NEAR(cam->fy, 535.92, 0.01);  // calibrated with a fixed aspect ratio of 1
  EXPECT_NEAR(cam->cx, 342.28, 0.01);
  EXPECT_NEAR(cam->cy, 235.57, 0.01);
  EXPECT_DOUBLE_EQ(cam->fx, 5.3591573396163199e+02);
  EXPECT_DOUBLE_EQ(cam->cx, 3.4228315473308373e+02);
  EXPECT_DOUBLE_EQ(cam->cy, 2.3557082909788173e+02);
  ASSERT_EQ(cam->distortion.size(), 5u);  // k1 k2 p1 p2 k3
  EXPECT_DOUBLE_EQ(cam->distortion[0], -2.6637260909660682e-01);
  EXPECT_DOUBLE_EQ(cam->distortion[3], -2.8122100441115472e-04);
  EXPECT_DOUBLE_EQ(cam->distortion[4], 2.3839153080878486e-01);
  EXPECT_TRUE(cam->HasDistortion());
}

TEST(ReadCalibrationYaml, UsesTheFallbackSizeWhenTheFileHasNone) {
  const std::string path = WriteText(CalibrationYaml(kGoodK, "-0.1, 0.01, 0., 0., 0.", /*size=*/""));
  absl::StatusOr<CameraIntrinsics> cam = ReadCalibrationYaml(path, 640, 480);
  ASSERT_TRUE(cam.ok()) << cam.status();
  EXPECT_EQ(cam->width, 640);
  EXPECT_EQ(cam->height, 480);
  cam = ReadCalibrationYaml(path);
  ASSERT_FALSE(cam.ok());
  EXPECT_THAT(cam.status().message(), HasSubstr("image_width"));
}

TEST(ReadCalibrationYaml, PrefersTheFileSizeOverTheFallback) {
  absl::StatusOr<CameraIntrinsics> cam = ReadCalibrationYaml(kLeftIntrinsics, 1280, 720);
  ASSERT_TRUE(cam.ok()) << cam.status();
  EXPECT_EQ(cam->width, 640);
  EXPECT_EQ(cam->height, 480);
}

TEST(WriteCalibrationYaml, WriteThenReadGivesTheSameIntrinsics) {
  absl::StatusOr<CameraIntrinsics> ref = ReadCalibrationYaml(kLeftIntrinsics);
  ASSERT_TRUE(ref.ok()) << ref.status();
  const std::string path = TempPath(".yml");
  ASSERT_TRUE(WriteCalibrationYaml(path, *ref, 0.393).ok());
  absl::StatusOr<CameraIntrinsics> back = ReadCalibrationYaml(path);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->width, ref->width);
  EXPECT_EQ(back->height, ref->height);
  EXPECT_DOUBLE_EQ(back->fx, ref->fx);
  EXPECT_DOUBLE_EQ(back->fy, ref->fy);
  EXPECT_DOUBLE_EQ(back->cx, ref->cx);
  EXPECT_DOUBLE_EQ(back->cy, ref->cy);
  ASSERT_EQ(back->distortion.size(), ref->distortion.size());
  for (size_t i = 0; i < ref->distortion.size(); ++i) EXPECT_DOUBLE_EQ(back->distortion[i], ref->distortion[i]) << i;
}

TEST(WriteCalibrationYaml, ACameraWithoutDistortionReadsBackWithoutDistortion) {
  CameraIntrinsics cam;
  cam.width = 1226;
  cam.height = 370;
  cam.fx = cam.fy = 707.0912;
  cam.cx = 601.8873;
  cam.cy = 183.1104;
  const std::string path = TempPath(".yml");
  ASSERT_TRUE(WriteCalibrationYaml(path, cam).ok());
  absl::StatusOr<CameraIntrinsics> back = ReadCalibrationYaml(path);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_DOUBLE_EQ(back->cx, 601.8873);
  EXPECT_FALSE(back->HasDistortion());
}

TEST(WriteCalibrationYaml, TheRollingShutterReadoutReadsBack) {
  CameraIntrinsics cam;
  cam.width = 640;
  cam.height = 480;
  cam.fx = cam.fy = 520.0;
  cam.cx = 319.5;
  cam.cy = 239.5;
  cam.readout_s = 0.021;
  const std::string path = TempPath(".yml");
  ASSERT_TRUE(WriteCalibrationYaml(path, cam).ok());
  absl::StatusOr<CameraIntrinsics> back = ReadCalibrationYaml(path);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_DOUBLE_EQ(back->readout_s, 0.021);
  const absl::StatusOr<CameraIntrinsics> bad =
      ParseCalibrationYaml(CalibrationYaml(kGoodK, "0., 0., 0., 0., 0.",
                                           "image_width: 640\nimage_height: 480\nrolling_shutter_readout_s: 3\n"),
                           "bad.yml", 0, 0);
  ASSERT_FALSE(bad.ok());
  EXPECT_THAT(bad.status().message(), HasSubstr("readout_s"));
}

TEST(WriteCalibrationYaml, RefusesInvalidIntrinsics) {
  CameraIntrinsics cam;
  cam.width = 640;
  cam.height = 480;
  cam.fx = 0.0;
  cam.fy = 500.0;
  cam.cx = 320.0;
  cam.cy = 240.0;
  const absl::Status st = WriteCalibrationYaml(TempPath(".yml"), cam);
  ASSERT_FALSE(st.ok());
  EXPECT_THAT(st.message(), HasSubstr("fx"));
}

TEST(ReadCalibrationYaml, AMissingFileIsNotFoundNamingThePath) {
  absl::StatusOr<CameraIntrinsics> cam = ReadCalibrationYaml("/nonexistent/dir/calib.yml");
  ASSERT_FALSE(cam.ok());
  EXPECT_EQ(cam.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(cam.status().message(), HasSubstr("/nonexistent/dir/calib.yml"));
}

TEST(ReadCalibrationYaml, AFileThatIsNotYamlIsAnError) {
  absl::StatusOr<CameraIntrinsics> cam = ReadCalibrationYaml(WriteText("this is { not: [ yaml\n"));
  ASSERT_FALSE(cam.ok());
  EXPECT_THAT(cam.status().message(), HasSubstr(TempPath(".yml")));
}

TEST(ReadCalibrationYaml, AMissingCameraMatrixIsNamed) {
  const std::string path = WriteText(
      "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n"
      "distortion_coefficients: !!opencv-matrix\n   rows: 5\n   cols: 1\n   dt: d\n   data: [ 0., 0., 0., 0., 0. ]\n");
  absl::StatusOr<CameraIntrinsics> cam = ReadCalibrationYaml(path);
  ASSERT_FALSE(cam.ok());
  EXPECT_EQ(cam.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(cam.status().message(), HasSubstr("camera_matrix"));
}

TEST(ReadCalibrationYaml, ACameraMatrixOfTheWrongShapeIsNamed) {
  const std::string path = WriteText(
      "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n"
      "camera_matrix: !!opencv-matrix\n   rows: 2\n   cols: 2\n   dt: d\n   data: [ 500., 0., 0., 500. ]\n");
  absl::StatusOr<CameraIntrinsics> cam = ReadCalibrationYaml(path);
  ASSERT_FALSE(cam.ok());
  EXPECT_THAT(cam.status().message(), HasSubstr("3x3"));
}

TEST(ReadCalibrationYaml, ACameraMatrixThatIsNotAMatrixIsNamed) {
  absl::StatusOr<CameraIntrinsics> cam =
      ReadCalibrationYaml(WriteText("%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: 500.\n"));
  ASSERT_FALSE(cam.ok());
  EXPECT_THAT(cam.status().message(), HasSubstr("`camera_matrix` is not an !!opencv-matrix"));
}

TEST(ReadCalibrationYaml, NanEntriesAreNamed) {
  absl::StatusOr<CameraIntrinsics> cam =
      ReadCalibrationYaml(WriteText(CalibrationYaml(".Nan, 0., 320., 0., 500., 240., 0., 0., 1.")));
  ASSERT_FALSE(cam.ok());
  EXPECT_THAT(cam.status().message(), AllOf(HasSubstr("camera.fx"), HasSubstr("not finite")));

  cam = ReadCalibrationYaml(WriteText(CalibrationYaml(kGoodK, "-0.1, .nan, 0., 0., 0.")));
  ASSERT_FALSE(cam.ok());
  EXPECT_THAT(cam.status().message(), AllOf(HasSubstr("camera.distortion[1]"), HasSubstr("not finite")));
}

TEST(ReadCalibrationYaml, APrincipalPointOutsideTheImageIsNamed) {
  absl::StatusOr<CameraIntrinsics> cam =
      ReadCalibrationYaml(WriteText(CalibrationYaml("500., 0., 700., 0., 500., 240., 0., 0., 1.")));
  ASSERT_FALSE(cam.ok());
  EXPECT_THAT(cam.status().message(),
              AllOf(HasSubstr("camera.cx"), HasSubstr("700"), HasSubstr("outside the image width 640")));
}

// Inputs the fuzzer (tests/fuzz/fuzz_calibration) found: OpenCV's own parser looped forever on
// the first and threw std::length_error on a mangled key; both are plain errors now.
TEST(ParseCalibrationYaml, MalformedFilesTheFuzzerFoundAreErrors) {
  const std::string looping =
      "%YAML:1.0\n-------%YAML:1.0\n----\n------------------------------------------$-----------------\x01------"
      "-----------------------------------2-------: !!openc~-matrix\n   rows:\xff\xff\xff\x0f--------------enc "
      "3~\n55813";
  EXPECT_FALSE(ParseCalibrationYaml(looping, "loop.yml").ok());
  const std::string huge = "camera_matrix: !!opencv-matrix\n  rows: 100000\n  cols: 100000\n  dt: d\n  data: [1]\n";
  const absl::StatusOr<CameraIntrinsics> cam = ParseCalibrationYaml(huge, "huge.yml", 640, 480);
  ASSERT_FALSE(cam.ok());
  EXPECT_THAT(cam.status().message(), HasSubstr("rows and cols from 1 to 16"));
  EXPECT_FALSE(ParseCalibrationYaml(std::string("\0\0{[", 4), "nul.yml").ok());
}

}  // namespace
}  // namespace marrt
