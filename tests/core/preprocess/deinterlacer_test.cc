// ViDein: on an interlaced frame whose fields come from two instants of a moving rendered scene,
// the motion-adaptive deinterlacer restores the first instant better than weave and bob; on a
// static scene weave is exact; field order and options are honoured.
#include "server/core/preprocess/deinterlacer.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "server/core/util/field_error.h"
#include "tests/core/preprocess/rendered_frames.h"

namespace marrt {
namespace {

using preprocess_test::Psnr;
using preprocess_test::RenderGray;
using preprocess_test::RenderRequest;

cv::Mat Restore(const cv::Mat& interlaced, DeinterlaceMethod method, FieldOrder order = FieldOrder::kTopFieldFirst,
                DeinterlaceReport* report = nullptr) {
  DeinterlacerOptions options;
  options.method = method;
  options.field_order = order;
  auto result = Deinterlace(interlaced, options);
  EXPECT_TRUE(result.ok()) << result.status();
  if (!result.ok()) return cv::Mat();
  if (report != nullptr) *report = result->report;
  return result->image;
}

TEST(DeinterlacerTest, MotionAdaptiveRestoresMovingSceneBetterThanWeaveAndBob) {
  // Orbit over 20 frames: ~4 degrees a frame, a large motion between the two fields.
  RenderRequest request;
  request.scenario = "orbit";
  request.frames = 20;
  const std::vector<cv::Mat> frames = RenderGray(request, 5, 2);
  ASSERT_EQ(frames.size(), 2u);
  auto interlaced = WeaveFields(frames[0], frames[1], FieldOrder::kTopFieldFirst);
  ASSERT_TRUE(interlaced.ok()) << interlaced.status();

  const double weave = Psnr(Restore(*interlaced, DeinterlaceMethod::kWeave), frames[0]);
  const double bob = Psnr(Restore(*interlaced, DeinterlaceMethod::kBob), frames[0]);
  const double blend = Psnr(Restore(*interlaced, DeinterlaceMethod::kLinearBlend), frames[0]);
  DeinterlaceReport report;
  const double adaptive =
      Psnr(Restore(*interlaced, DeinterlaceMethod::kMotionAdaptive, FieldOrder::kTopFieldFirst, &report), frames[0]);
  std::printf(
      "PSNR vs frame t: weave %.2f dB, bob %.2f dB, blend %.2f dB, motion adaptive %.2f dB "
      "(%.1f%% of the other field interpolated)\n",
      weave, bob, blend, adaptive, 100.0 * report.interpolated_fraction);
  EXPECT_GT(adaptive, weave);
  EXPECT_GT(adaptive, bob);
  EXPECT_GT(report.interpolated_fraction, 0.0);
  EXPECT_LT(report.interpolated_fraction, 1.0);
}

TEST(DeinterlacerTest, WeaveIsExactOnStaticScene) {
  const std::vector<cv::Mat> frames = RenderGray(RenderRequest{}, 3, 1);
  ASSERT_EQ(frames.size(), 1u);
  auto interlaced = WeaveFields(frames[0], frames[0], FieldOrder::kTopFieldFirst);
  ASSERT_TRUE(interlaced.ok());
  EXPECT_EQ(cv::norm(Restore(*interlaced, DeinterlaceMethod::kWeave), frames[0], cv::NORM_INF), 0.0);
  DeinterlaceReport report;
  const double adaptive =
      Psnr(Restore(*interlaced, DeinterlaceMethod::kMotionAdaptive, FieldOrder::kTopFieldFirst, &report), frames[0]);
  const double bob = Psnr(Restore(*interlaced, DeinterlaceMethod::kBob), frames[0]);
  std::printf("static scene: motion adaptive %.2f dB (%.2f%% interpolated), bob %.2f dB\n", adaptive,
              100.0 * report.interpolated_fraction, bob);
  EXPECT_GT(adaptive, bob);
}

TEST(DeinterlacerTest, FieldOrderSelectsWhichFieldIsKept) {
  cv::Mat first(6, 4, CV_8UC1, cv::Scalar(10)), second(6, 4, CV_8UC1, cv::Scalar(200));
  auto bff = WeaveFields(first, second, FieldOrder::kBottomFieldFirst);
  ASSERT_TRUE(bff.ok());
  EXPECT_EQ(bff->at<uint8_t>(0, 0), 200);  // top field from the later instant
  EXPECT_EQ(bff->at<uint8_t>(1, 0), 10);
  const cv::Mat bob = Restore(*bff, DeinterlaceMethod::kBob, FieldOrder::kBottomFieldFirst);
  EXPECT_EQ(cv::norm(bob, first, cv::NORM_INF), 0.0);
  const cv::Mat adaptive = Restore(*bff, DeinterlaceMethod::kMotionAdaptive, FieldOrder::kBottomFieldFirst);
  EXPECT_EQ(cv::norm(adaptive, first, cv::NORM_INF), 0.0);
}

TEST(DeinterlacerTest, HandlesColourFrames) {
  cv::Mat first(8, 8, CV_8UC3, cv::Scalar(10, 20, 30)), second(8, 8, CV_8UC3, cv::Scalar(90, 20, 30));
  auto interlaced = WeaveFields(first, second, FieldOrder::kTopFieldFirst);
  ASSERT_TRUE(interlaced.ok());
  EXPECT_EQ(cv::norm(Restore(*interlaced, DeinterlaceMethod::kMotionAdaptive), first, cv::NORM_INF), 0.0);
  const cv::Mat blend = Restore(*interlaced, DeinterlaceMethod::kLinearBlend);
  EXPECT_EQ(blend.type(), CV_8UC3);
  EXPECT_EQ(blend.at<cv::Vec3b>(2, 2)[0], 50);  // (90 + 2·10 + 90) / 4 on an even row
}

TEST(DeinterlacerTest, RejectsBadOptionsAndImages) {
  DeinterlacerOptions options;
  options.motion_threshold = 300;
  EXPECT_EQ(ErrorField(options.Check()), "motion_threshold");
  EXPECT_EQ(ErrorField(Deinterlace(cv::Mat(), DeinterlacerOptions{}).status()), "image");
  EXPECT_EQ(ErrorField(Deinterlace(cv::Mat(1, 8, CV_8UC1), DeinterlacerOptions{}).status()), "image");
  EXPECT_EQ(ErrorField(Deinterlace(cv::Mat(8, 8, CV_32FC1), DeinterlacerOptions{}).status()), "image");
  EXPECT_EQ(
      ErrorField(WeaveFields(cv::Mat(8, 8, CV_8UC1), cv::Mat(6, 8, CV_8UC1), FieldOrder::kTopFieldFirst).status()),
      "second");
}

}  // namespace
}  // namespace marrt
