// Shi-Tomasi on a frame's shared derivatives (server/core/track/shi_tomasi.h) against
// cv::goodFeaturesToTrack, kept here as the reference only, on rendered 640x480 frames with the
// extractor's parameters (quality 0.005, 5x5 blocks, 12 px apart, at most 2000), with and
// without a mask: for the same gradient operator it finds exactly OpenCV's corners (Sobel
// derivatives against gradientSize 3, the old default path; the pipeline's Scharr ones against
// gradientSize CV_SCHARR); across operators — the pipeline's Scharr corners against the old
// Sobel path — most of them lie within 1 px of one of OpenCV's (the rest are other picks of the
// 12 px spacing where a small change of the response reorders close corners; printed). The
// corners come strongest first; the stand-alone and shared forms detect the same. It prints the
// time of ours (the derivatives included) and OpenCV's for one frame.
#include "server/core/track/shi_tomasi.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include "tests/core/median_timing.h"

#include "absl/strings/str_cat.h"
#include "server/core/preprocess/gradient_calculator.h"
#include "server/core/track/feature_extractor.h"
#include "tests/core/preprocess/rendered_frames.h"

namespace marrt {
namespace {

using preprocess_test::RenderGray;
using preprocess_test::RenderRequest;

// Rendered 640x480 frames of three scenarios (two views each), rendered once.
const std::vector<cv::Mat>& Frames() {
  static const std::vector<cv::Mat>* frames = [] {
    auto* out = new std::vector<cv::Mat>;
    for (const char* scenario : {"orbit", "handheld", "forward"}) {
      for (const int index : {0, 19}) {
        const std::vector<cv::Mat> f =
            RenderGray(RenderRequest{.scenario = scenario, .frames = 30, .width = 640, .height = 480}, index, 1);
        if (f.size() == 1u) out->push_back(f[0]);
      }
    }
    return out;
  }();
  return *frames;
}

// The share of `a` that lies within `radius` px of some point of `b`.
double ShareNear(const std::vector<cv::Point2f>& a, const std::vector<cv::Point2f>& b, double radius) {
  if (a.empty()) return 0.0;
  int near = 0;
  for (const cv::Point2f& p : a) {
    near += std::any_of(b.begin(), b.end(), [&](const cv::Point2f& q) { return cv::norm(p - q) <= radius; });
  }
  return static_cast<double>(near) / static_cast<double>(a.size());
}

FrameDerivatives Derivatives(const cv::Mat& gray, GradientOperator op) {
  FrameDerivativesOptions options;
  options.gradient.op = op;
  options.margin_px = 31;  // as the Pre-processor keeps them
  absl::StatusOr<FrameDerivatives> d = ComputeFrameDerivatives(gray, options);
  EXPECT_TRUE(d.ok()) << d.status();
  return d.ok() ? *std::move(d) : FrameDerivatives{};
}

// The mask FeatureExtractor::Detect draws around existing features: here a 7x5 grid of them.
cv::Mat GridMask(cv::Size size, int radius) {
  cv::Mat mask(size, CV_8UC1, cv::Scalar(255));
  for (int gy = 1; gy <= 5; ++gy)
    for (int gx = 1; gx <= 7; ++gx) {
      cv::circle(mask, cv::Point(gx * size.width / 8, gy * size.height / 6), radius, cv::Scalar(0), cv::FILLED);
    }
  return mask;
}

// cv::goodFeaturesToTrack with the extractor's parameters; gradient_size 3 is Sobel (its default,
// what FeEx called before), CV_SCHARR (-1) Scharr.
std::vector<cv::Point2f> OpenCvCorners(const cv::Mat& gray, const FeatureExtractorOptions& o, const cv::Mat& mask,
                                       int gradient_size = 3) {
  std::vector<cv::Point2f> corners;
  cv::goodFeaturesToTrack(gray, corners, std::min(4 * o.max_features, 20000), o.quality_level, o.min_distance_px, mask,
                          o.block_size, gradient_size);
  return corners;
}

TEST(ShiTomasi, FindsOpenCvsCornersFromSharedDerivatives) {
  ASSERT_EQ(Frames().size(), 6u);
  const FeatureExtractorOptions options;  // Shi-Tomasi, the pipeline's parameters
  const FeatureExtractor extractor(options);
  double worst_across = 1.0;
  for (size_t f = 0; f < Frames().size(); ++f) {
    const cv::Mat& gray = Frames()[f];
    for (const bool masked : {false, true}) {
      const cv::Mat mask = masked ? GridMask(gray.size(), static_cast<int>(options.min_distance_px))
                                  : cv::Mat(gray.size(), CV_8UC1, cv::Scalar(255));
      const std::vector<cv::Point2f> opencv_sobel = OpenCvCorners(gray, options, mask);
      const std::vector<cv::Point2f> opencv_scharr = OpenCvCorners(gray, options, mask, cv::FILTER_SCHARR);
      const std::vector<cv::Point2f> sobel = extractor.Candidates(Derivatives(gray, GradientOperator::kSobel), mask);
      const std::vector<cv::Point2f> scharr = extractor.Candidates(Derivatives(gray, GradientOperator::kScharr), mask);
      ASSERT_GT(opencv_sobel.size(), 500u);
      const std::string what = absl::StrCat("frame ", f, masked ? " masked" : "");
      // The same operator: OpenCV's very corners, at the very pixels, in both directions.
      EXPECT_GE(ShareNear(sobel, opencv_sobel, 0.0), 0.99) << what;
      EXPECT_GE(ShareNear(opencv_sobel, sobel, 0.0), 0.99) << what;
      EXPECT_GE(ShareNear(scharr, opencv_scharr, 0.0), 0.99) << what;
      EXPECT_GE(ShareNear(opencv_scharr, scharr, 0.0), 0.99) << what;
      // Across operators: the pipeline's corners against the old path's.
      const double ours_near = ShareNear(scharr, opencv_sobel, 1.0), theirs_near = ShareNear(opencv_sobel, scharr, 1.0);
      worst_across = std::min({worst_across, ours_near, theirs_near});
      std::printf(
          "%s: OpenCV Sobel %zu, Scharr %zu corners; ours from Sobel derivatives %zu (%.1f %% at OpenCV's pixels), "
          "from Scharr %zu (%.1f %% at OpenCV Scharr's pixels; %.1f %% within 1 px of OpenCV Sobel's, %.1f %% "
          "of those within 1 px of ours)\n",
          what.c_str(), opencv_sobel.size(), opencv_scharr.size(), sobel.size(),
          100.0 * ShareNear(sobel, opencv_sobel, 0.0), scharr.size(), 100.0 * ShareNear(scharr, opencv_scharr, 0.0),
          100.0 * ours_near, 100.0 * theirs_near);
      EXPECT_GE(ours_near, 0.85) << what;
      EXPECT_GE(theirs_near, 0.85) << what;
      for (const cv::Point2f& p : scharr) EXPECT_TRUE(mask.at<uchar>(cvRound(p.y), cvRound(p.x))) << p;
    }
  }
  std::printf("across operators, worst share within 1 px: %.1f %%\n", 100.0 * worst_across);
}

// What the tracker gets (FeatureExtractor::Detect, 500 grid-bucketed corners): the pipeline's,
// on Scharr derivatives, against the old path's (Sobel derivatives: OpenCV's corners, above).
TEST(ShiTomasi, DetectedFeaturesAcrossOperators) {
  ASSERT_EQ(Frames().size(), 6u);
  const FeatureExtractor extractor{FeatureExtractorOptions{}};
  for (size_t f = 0; f < Frames().size(); ++f) {
    const std::vector<cv::Point2f> ours = extractor.Detect(Derivatives(Frames()[f], GradientOperator::kScharr), {});
    const std::vector<cv::Point2f> old = extractor.Detect(Derivatives(Frames()[f], GradientOperator::kSobel), {});
    ASSERT_EQ(ours.size(), old.size());
    std::printf("frame %zu: %zu features, %.1f %% within 1 px of the old path's, %.1f %% within 3 px\n", f, ours.size(),
                100.0 * ShareNear(ours, old, 1.0), 100.0 * ShareNear(ours, old, 3.0));
    EXPECT_GE(ShareNear(ours, old, 1.0), 0.85) << "frame " << f;
  }
}

TEST(ShiTomasi, CornersComeStrongestFirstAndAboveTheQualityLevel) {
  ASSERT_FALSE(Frames().empty());
  const FrameDerivatives d = Derivatives(Frames()[0], GradientOperator::kScharr);
  const cv::Mat eigen = MinEigenvalueImage(d.dxdy, 5);
  double max_value = 0.0;
  cv::minMaxLoc(eigen, nullptr, &max_value);
  const std::vector<cv::Point2f> corners = ShiTomasiCorners(d.dxdy, 5, 0.01, cv::Mat());
  ASSERT_GT(corners.size(), 100u);
  float previous = static_cast<float>(max_value);
  for (const cv::Point2f& p : corners) {
    const float v = eigen.at<float>(cvRound(p.y), cvRound(p.x));
    EXPECT_LE(v, previous) << p;
    EXPECT_GT(v, 0.01 * max_value) << p;
    previous = v;
  }
  EXPECT_EQ(eigen.at<float>(cvRound(corners[0].y), cvRound(corners[0].x)), static_cast<float>(max_value));
}

TEST(ShiTomasi, StandAloneAndSharedDetectionAgree) {
  ASSERT_FALSE(Frames().empty());
  FeatureExtractorOptions options;
  options.max_features = 300;
  const FeatureExtractor extractor(options);
  const std::vector<cv::Point2f> existing = {{100, 100}, {320, 240}};
  FrameDerivativesOptions shared;
  shared.margin_px = 31;
  auto frame = ComputeFrameDerivatives(Frames()[0], shared);
  ASSERT_TRUE(frame.ok());
  EXPECT_EQ(extractor.Detect(*frame, existing), extractor.Detect(Frames()[0], existing));
}

using testing_timing::MedianMicros;

// Prints only: timings on a shared machine are no pass/fail criterion.
TEST(ShiTomasi, TimingAgainstGoodFeaturesToTrack) {
  ASSERT_FALSE(Frames().empty());
  const cv::Mat& gray = Frames()[0];
  const FeatureExtractorOptions options;
  const FeatureExtractor extractor(options);
  const cv::Mat mask(gray.size(), CV_8UC1, cv::Scalar(255));
  FrameDerivativesOptions shared;
  shared.margin_px = 31;
  size_t sink = 0;
  constexpr int kRepeats = 31;
  // Interleaved rounds so that a load change on the machine hits both alike.
  std::vector<double> opencv_us, opencv_scharr_us, ours_us, derivatives_us, corners_us;
  for (int round = 0; round < 3; ++round) {
    opencv_us.push_back(MedianMicros([&] { sink += OpenCvCorners(gray, options, mask).size(); }, kRepeats));
    opencv_scharr_us.push_back(
        MedianMicros([&] { sink += OpenCvCorners(gray, options, mask, cv::FILTER_SCHARR).size(); }, kRepeats));
    ours_us.push_back(MedianMicros(
        [&] { sink += extractor.Candidates(*ComputeFrameDerivatives(gray, shared), mask).size(); }, kRepeats));
    const FrameDerivatives d = *ComputeFrameDerivatives(gray, shared);
    derivatives_us.push_back(MedianMicros([&] { sink += ComputeFrameDerivatives(gray, shared)->dxdy.cols; }, kRepeats));
    corners_us.push_back(MedianMicros([&] { sink += extractor.Candidates(d, mask).size(); }, kRepeats));
  }
  auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  std::printf(
      "Shi-Tomasi candidates, 640x480, median of %d x 3 rounds: cv::goodFeaturesToTrack %.0f us (Sobel, the old "
      "path; %.0f us with Scharr); ours %.0f us (the frame's derivatives %.0f us, shared with KLT and ShaCal, + "
      "corners from them %.0f us)\n",
      kRepeats, median(opencv_us), median(opencv_scharr_us), median(ours_us), median(derivatives_us),
      median(corners_us));
  EXPECT_GT(sink, 0u);
}

}  // namespace
}  // namespace marrt
