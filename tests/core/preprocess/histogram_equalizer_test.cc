// HEqual: on a low-contrast version of a rendered frame, global equalisation and CLAHE both let a
// fixed-threshold FAST detector find more corners than on the frame as is; options are checked.
#include "server/core/preprocess/histogram_equalizer.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <opencv2/features2d.hpp>

#include "server/core/util/field_error.h"
#include "tests/core/preprocess/rendered_frames.h"

namespace marrt {
namespace {

using preprocess_test::RenderGray;
using preprocess_test::RenderRequest;

int FastCorners(const cv::Mat& gray) {
  std::vector<cv::KeyPoint> keypoints;
  cv::FAST(gray, keypoints, /*threshold=*/20, /*nonmaxSuppression=*/true);
  return static_cast<int>(keypoints.size());
}

cv::Mat Equalize(const cv::Mat& gray, EqualizationMethod method, HistogramEqualizerReport* report) {
  HistogramEqualizerOptions options;
  options.method = method;
  auto equalizer = HistogramEqualizer::Create(options);
  EXPECT_TRUE(equalizer.ok()) << equalizer.status();
  auto out = equalizer->Apply(gray);
  EXPECT_TRUE(out.ok()) << out.status();
  *report = out->report;
  return out->image;
}

TEST(HistogramEqualizerTest, EqualisationFindsMoreFeaturesOnLowContrastScene) {
  RenderRequest request;
  request.scenario = "orbit";
  const std::vector<cv::Mat> frames = RenderGray(request, 0, 1);
  ASSERT_EQ(frames.size(), 1u);
  cv::Mat low;  // 20% contrast around mid grey
  frames[0].convertTo(low, CV_8U, 0.2, 0.4 * 255.0);

  HistogramEqualizerReport global_report, clahe_report;
  const int original = FastCorners(frames[0]);
  const int none = FastCorners(low);
  const int global = FastCorners(Equalize(low, EqualizationMethod::kGlobal, &global_report));
  const int clahe = FastCorners(Equalize(low, EqualizationMethod::kClahe, &clahe_report));
  std::printf(
      "FAST(20) corners: original %d, 20%% contrast %d, + global equalisation %d, + CLAHE %d; "
      "contrast (std) %.1f -> global %.1f, CLAHE %.1f\n",
      original, none, global, clahe, global_report.contrast_before, global_report.contrast_after,
      clahe_report.contrast_after);
  EXPECT_GT(global, none);
  EXPECT_GT(clahe, none);
  EXPECT_GT(global_report.contrast_after, global_report.contrast_before);
  EXPECT_GT(clahe_report.contrast_after, clahe_report.contrast_before);
}

TEST(HistogramEqualizerTest, NoneIsIdentityAndGlobalMatchesOpenCv) {
  cv::Mat gray(40, 60, CV_8UC1);
  cv::RNG rng(3);
  rng.fill(gray, cv::RNG::UNIFORM, 90, 130);
  HistogramEqualizerReport report;
  EXPECT_EQ(cv::norm(Equalize(gray, EqualizationMethod::kNone, &report), gray, cv::NORM_INF), 0.0);
  cv::Mat expected;
  cv::equalizeHist(gray, expected);
  EXPECT_EQ(cv::norm(Equalize(gray, EqualizationMethod::kGlobal, &report), expected, cv::NORM_INF), 0.0);
}

TEST(HistogramEqualizerTest, RejectsBadOptionsAndImages) {
  HistogramEqualizerOptions options;
  options.clip_limit = 0.0;
  EXPECT_EQ(ErrorField(options.Check()), "clip_limit");
  options = HistogramEqualizerOptions{};
  options.tiles_x = 0;
  EXPECT_EQ(ErrorField(HistogramEqualizer::Create(options).status()), "tiles_x");
  options = HistogramEqualizerOptions{};
  options.tiles_y = 65;
  EXPECT_EQ(ErrorField(options.Check()), "tiles_y");
  HistogramEqualizer equalizer{HistogramEqualizerOptions{}};
  EXPECT_EQ(ErrorField(equalizer.Apply(cv::Mat(4, 4, CV_8UC3)).status()), "image");
}

}  // namespace
}  // namespace marrt
