// FeEx and FeaM (thesis 4.3.1–4.3.2) on rendered frames: every detector (Shi-Tomasi, FAST, ORB)
// spreads the requested number of corners over the grid, min_distance apart and away from the
// existing ones; KLT follows them into the next frame to where the ground truth puts them
// (sub-pixel), and the forward-backward and ZMCC checks drop a track whose patch was replaced
// (an occlusion) that KLT alone would have kept. The pyramid built on a frame's shared
// derivatives is bit-identical to cv::buildOpticalFlowPyramid's, borders included, and uses the
// derivatives in place (its cost against OpenCV's builder is printed).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <vector>

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include "tests/core/median_timing.h"

#include "absl/strings/str_cat.h"

#include "server/core/track/feature_extractor.h"
#include "server/core/track/feature_matcher.h"
#include "tests/core/preprocess/rendered_frames.h"

namespace marrt {
namespace {

using preprocess_test::RenderGray;
using preprocess_test::RenderRequest;

class FeatureTracking : public ::testing::TestWithParam<FeatureDetector> {};

TEST_P(FeatureTracking, CornersSpreadOverTheGridAndKeepTheirDistance) {
  const std::vector<cv::Mat> frames = RenderGray(RenderRequest{.scenario = "orbit", .width = 640, .height = 480}, 0, 1);
  ASSERT_EQ(frames.size(), 1u);
  FeatureExtractorOptions options;
  options.detector = GetParam();
  options.max_features = 300;
  const FeatureExtractor extractor(options);
  const std::vector<cv::Point2f> existing = {{100, 100}, {320, 240}};
  const std::vector<cv::Point2f> corners = extractor.Detect(frames[0], existing);
  EXPECT_EQ(corners.size(), 298u) << FeatureDetectorName(GetParam());
  // Every grid cell that the room's texture fills gets some.
  std::vector<int> per_cell(options.grid_cols * options.grid_rows, 0);
  for (const cv::Point2f& p : corners) {
    ++per_cell[std::min(5, static_cast<int>(p.y / 80)) * 8 + std::min(7, static_cast<int>(p.x / 80))];
    for (const cv::Point2f& e : existing) EXPECT_GE(cv::norm(p - e), options.min_distance_px - 1.0);
  }
  int empty = 0;
  for (int n : per_cell) empty += n == 0;
  EXPECT_LE(empty, 4) << FeatureDetectorName(GetParam());
  int close = 0;
  for (size_t i = 0; i < corners.size(); ++i) {
    for (size_t j = i + 1; j < corners.size(); ++j)
      close += cv::norm(corners[i] - corners[j]) < options.min_distance_px - 0.5;
  }
  EXPECT_EQ(close, 0);
}

TEST_P(FeatureTracking, KltFollowsTheCornersAndTheChecksDropAReplacedOne) {
  const std::vector<cv::Mat> frames = RenderGray(RenderRequest{.scenario = "orbit"}, 0, 1);
  ASSERT_EQ(frames.size(), 1u);
  // The next frame: the same image moved by a known sub-pixel shift.
  const cv::Point2f shift(2.3f, -1.6f);
  cv::Mat next;
  const cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, shift.x, 0, 1, shift.y);
  cv::warpAffine(frames[0], next, m, frames[0].size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  FeatureExtractorOptions options;
  options.detector = GetParam();
  options.max_features = 150;
  const std::vector<cv::Point2f> corners = FeatureExtractor(options).Detect(frames[0], {});
  ASSERT_GT(corners.size(), 100u);
  // Replace the content around one corner (well inside the image) with another part of the image.
  size_t victim = 0;
  for (size_t i = 0; i < corners.size(); ++i) {
    const cv::Point2f c = corners[i];
    if (c.x > 60 && c.y > 60 && c.x < next.cols - 60 && c.y < next.rows - 60) victim = i;
  }
  const cv::Point2f moved = corners[victim] + shift;
  const cv::Rect target(static_cast<int>(moved.x) - 14, static_cast<int>(moved.y) - 14, 29, 29);
  const cv::Rect source(target.x < next.cols / 2 ? target.x + 100 : target.x - 100,
                        target.y < next.rows / 2 ? target.y + 60 : target.y - 60, 29, 29);
  const cv::Mat patch = next(source).clone();
  patch.copyTo(next(target));
  const FeatureMatcher matcher{FeatureMatcherOptions{}};
  std::vector<cv::Point2f> tracked;
  std::vector<unsigned char> ok;
  matcher.Track(matcher.BuildPyramid(frames[0]), matcher.BuildPyramid(next), corners, &tracked, &ok);
  EXPECT_FALSE(ok[victim]) << "a track into a replaced patch survived, at " << tracked[victim];
  int kept = 0, accurate = 0, near_victim = 0, wrong = 0;
  for (size_t i = 0; i < corners.size(); ++i) {
    const bool disturbed = cv::norm(corners[i] + shift - moved) < 40.0;  // its window saw the paste
    near_victim += disturbed;
    if (!ok[i] || disturbed) continue;
    ++kept;
    const double error = cv::norm(tracked[i] - (corners[i] + shift));
    accurate += error < 0.25;  // linear interpolation blurs the shifted copy
    wrong += error > 1.0;
  }
  EXPECT_GE(kept, static_cast<int>(0.9 * (corners.size() - near_victim))) << FeatureDetectorName(GetParam());
  EXPECT_GE(accurate, kept - 2);
  EXPECT_EQ(wrong, 0);
}

INSTANTIATE_TEST_SUITE_P(Detectors, FeatureTracking,
                         ::testing::Values(FeatureDetector::kShiTomasi, FeatureDetector::kFast, FeatureDetector::kOrb),
                         [](const ::testing::TestParamInfo<FeatureDetector>& p) {
                           return std::string(p.param == FeatureDetector::kShiTomasi ? "ShiTomasi"
                                              : p.param == FeatureDetector::kFast    ? "Fast"
                                                                                     : "Orb");
                         });

// `level` widened by `border` pixels on every side (what KLT may read around it).
cv::Mat WithBorder(const cv::Mat& level, int border) {
  cv::Mat m = level;
  m.adjustROI(border, border, border, border);
  return m;
}

TEST(FeatureMatcher, PyramidOnSharedDerivativesIsOpenCvsBitForBit) {
  const std::vector<cv::Mat> frames = RenderGray(RenderRequest{.scenario = "orbit", .width = 640, .height = 480}, 0, 1);
  ASSERT_EQ(frames.size(), 1u);
  const cv::Mat odd = frames[0](cv::Rect(5, 7, 333, 251)).clone();
  const cv::Mat tiny = frames[0](cv::Rect(100, 100, 70, 50)).clone();  // stops after two levels for 15x15 windows
  struct Case {
    cv::Mat gray;
    int window_px, levels;
  };
  for (const Case& c :
       {Case{frames[0], 15, 3}, Case{odd, 15, 3}, Case{tiny, 15, 3}, Case{frames[0], 21, 0}, Case{odd, 41, 2}}) {
    FeatureMatcherOptions options;
    options.window_px = c.window_px;
    options.levels = c.levels;
    const FeatureMatcher matcher(options);
    FrameDerivativesOptions derivative_options;
    derivative_options.margin_px = 31;  // the Pre-processor's; smaller than a 41 px window: copied
    auto frame = ComputeFrameDerivatives(c.gray, derivative_options);
    ASSERT_TRUE(frame.ok()) << frame.status();
    const ImagePyramid ours = matcher.BuildPyramid(*frame);
    std::vector<cv::Mat> reference;
    cv::buildOpticalFlowPyramid(c.gray, reference, cv::Size(c.window_px, c.window_px), c.levels, true);
    const std::string what = absl::StrCat(c.gray.cols, "x", c.gray.rows, " window ", c.window_px, " levels ", c.levels);
    ASSERT_EQ(ours.levels.size(), reference.size()) << what;
    EXPECT_EQ(ours.size, c.gray.size());
    for (size_t i = 0; i < reference.size(); ++i) {
      ASSERT_EQ(ours.levels[i].type(), reference[i].type()) << what << " level " << i;
      ASSERT_EQ(ours.levels[i].size(), reference[i].size()) << what << " level " << i;
      EXPECT_EQ(cv::norm(WithBorder(ours.levels[i], c.window_px), WithBorder(reference[i], c.window_px), cv::NORM_INF),
                0.0)
          << what << " level " << i;
    }
    // The shared derivatives are the pyramid's own when their margin covers the window.
    EXPECT_EQ(ours.levels[1].data == frame->dxdy.data, c.window_px <= 31) << what;
  }
  // Derivatives that lost their margin (a clone) are padded by a copy, not read beyond their end.
  FrameDerivativesOptions derivative_options;
  derivative_options.margin_px = 31;
  auto cloned = ComputeFrameDerivatives(frames[0], derivative_options);
  ASSERT_TRUE(cloned.ok());
  cloned->dxdy = cloned->dxdy.clone();
  const ImagePyramid padded = FeatureMatcher{FeatureMatcherOptions{}}.BuildPyramid(*cloned);
  EXPECT_NE(padded.levels[1].data, cloned->dxdy.data);
  std::vector<cv::Mat> expected;
  cv::buildOpticalFlowPyramid(frames[0], expected, cv::Size(15, 15), 3, true);
  EXPECT_EQ(cv::norm(WithBorder(padded.levels[1], 15), WithBorder(expected[1], 15), cv::NORM_INF), 0.0);
  // The stand-alone form builds the same.
  const FeatureMatcher matcher{FeatureMatcherOptions{}};
  const ImagePyramid alone = matcher.BuildPyramid(frames[0]);
  std::vector<cv::Mat> reference;
  cv::buildOpticalFlowPyramid(frames[0], reference, cv::Size(15, 15), 3, true);
  ASSERT_EQ(alone.levels.size(), reference.size());
  for (size_t i = 0; i < reference.size(); ++i) {
    EXPECT_EQ(cv::norm(WithBorder(alone.levels[i], 15), WithBorder(reference[i], 15), cv::NORM_INF), 0.0) << i;
  }
}

using testing_timing::MedianMicros;

// Prints only (timings on a shared machine are no pass/fail criterion): what a 640x480 frame's
// pyramid costs, OpenCV's builder against the shared derivatives (igrac) plus BuildPyramid on them.
TEST(FeatureMatcher, PyramidTiming) {
  const std::vector<cv::Mat> frames = RenderGray(RenderRequest{.scenario = "orbit", .width = 640, .height = 480}, 0, 1);
  ASSERT_EQ(frames.size(), 1u);
  const FeatureMatcher matcher{FeatureMatcherOptions{}};
  FrameDerivativesOptions shared;
  shared.margin_px = 31;  // the Pre-processor's
  constexpr int kRepeats = 101;
  size_t sink = 0;
  const double opencv_us = MedianMicros(
      [&] {
        std::vector<cv::Mat> levels;
        cv::buildOpticalFlowPyramid(frames[0], levels, cv::Size(15, 15), 3, true);
        sink += levels.size();
      },
      kRepeats);
  const double igrac_us =
      MedianMicros([&] { sink += ComputeFrameDerivatives(frames[0], shared)->dxdy.cols; }, kRepeats);
  const FrameDerivatives frame = *ComputeFrameDerivatives(frames[0], shared);
  const double pyramid_us = MedianMicros([&] { sink += matcher.BuildPyramid(frame).levels.size(); }, kRepeats);
  std::printf(
      "KLT pyramid, 640x480, 15x15 windows, 3 levels, median of %d: cv::buildOpticalFlowPyramid %.0f us; "
      "shared derivatives (igrac) %.0f us + BuildPyramid on them (pyramid) %.0f us\n",
      kRepeats, opencv_us, igrac_us, pyramid_us);
  EXPECT_GT(sink, 0u);
}

TEST(FeatureExtractorOptions, CheckNamesTheBadField) {
  FeatureExtractorOptions o;
  o.fast_threshold = 0;
  EXPECT_NE(o.Check().message().find("features.fast_threshold"), absl::string_view::npos);
  o = FeatureExtractorOptions();
  o.orb_scale_factor = 1.0;
  EXPECT_NE(o.Check().message().find("features.orb_scale_factor"), absl::string_view::npos);
  FeatureMatcherOptions m;
  m.zncc_patch_px = 4;
  EXPECT_NE(m.Check().message().find("klt.zncc_patch_px"), absl::string_view::npos);
}

}  // namespace
}  // namespace marrt
