// FeEx and FeaM (thesis 4.3.1–4.3.2) on rendered frames: every detector (Shi-Tomasi, FAST, ORB)
// spreads the requested number of corners over the grid, min_distance apart and away from the
// existing ones; KLT follows them into the next frame to where the ground truth puts them
// (sub-pixel), and the forward-backward and ZMCC checks drop a track whose patch was replaced
// (an occlusion) that KLT alone would have kept.
#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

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
    for (size_t j = i + 1; j < corners.size(); ++j) close += cv::norm(corners[i] - corners[j]) < options.min_distance_px - 0.5;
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
