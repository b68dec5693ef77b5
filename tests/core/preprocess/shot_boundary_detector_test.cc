// ShoBouD: a rendered sequence that joins two different scenes is cut exactly at the join and
// nowhere else, continuous rendered sequences are never cut, the static-camera vtest.avi clip
// (people walking) yields no cut, and options are checked by name.
#include "server/core/preprocess/shot_boundary_detector.h"

#include <algorithm>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "server/core/util/field_error.h"
#include "tests/core/preprocess/rendered_frames.h"

namespace marrt {
namespace {

using preprocess_test::RenderGray;
using preprocess_test::RenderRequest;

struct CutSummary {
  std::vector<int> cuts;
  double min_ncc = 1.0, max_distance = 0.0;  // over the frames that are not cuts
  double cut_ncc = 1.0, cut_distance = 0.0;  // at the last cut
};

CutSummary Detect(const std::vector<cv::Mat>& frames) {
  ShotBoundaryDetector detector{ShotBoundaryDetectorOptions{}};
  CutSummary s;
  for (size_t i = 0; i < frames.size(); ++i) {
    auto report = detector.Process(frames[i]);
    EXPECT_TRUE(report.ok()) << report.status();
    if (!report.ok()) continue;
    EXPECT_EQ(report->first_frame, i == 0);
    if (report->cut) {
      s.cuts.push_back(static_cast<int>(i));
      s.cut_ncc = report->ncc;
      s.cut_distance = report->histogram_distance;
    } else {
      s.min_ncc = std::min(s.min_ncc, report->ncc);
      s.max_distance = std::max(s.max_distance, report->histogram_distance);
    }
  }
  return s;
}

TEST(ShotBoundaryDetectorTest, JoinOfTwoScenesIsCutExactlyAtTheJoin) {
  RenderRequest first;
  first.scenario = "orbit";
  first.frames = 60;
  first.seed = 1;
  RenderRequest second;
  second.scenario = "forward";
  second.frames = 60;
  second.seed = 7;
  std::vector<cv::Mat> frames = RenderGray(first, 0, 12);
  const std::vector<cv::Mat> b = RenderGray(second, 0, 12);
  ASSERT_EQ(frames.size(), 12u);
  ASSERT_EQ(b.size(), 12u);
  frames.insert(frames.end(), b.begin(), b.end());
  const CutSummary s = Detect(frames);
  std::printf("joined orbit(seed 1) + forward(seed 7): cuts at");
  for (int c : s.cuts) std::printf(" %d", c);
  std::printf("; at the cut NCC %.3f, distance %.3f; elsewhere NCC >= %.3f, distance <= %.3f\n", s.cut_ncc,
              s.cut_distance, s.min_ncc, s.max_distance);
  EXPECT_EQ(s.cuts, std::vector<int>{12});
}

TEST(ShotBoundaryDetectorTest, ContinuousRenderedSequencesAreNeverCut) {
  for (const char* scenario : {"handheld", "orbit", "rotation"}) {
    RenderRequest request;
    request.scenario = scenario;
    request.frames = 40;
    request.noise_sigma = 2.0;
    const std::vector<cv::Mat> frames = RenderGray(request, 0, 20);
    ASSERT_EQ(frames.size(), 20u);
    const CutSummary s = Detect(frames);
    std::printf("%s (40-frame path, 20 frames): %zu cuts; NCC >= %.3f, distance <= %.3f\n", scenario, s.cuts.size(),
                s.min_ncc, s.max_distance);
    EXPECT_TRUE(s.cuts.empty()) << scenario;
  }
}

TEST(ShotBoundaryDetectorTest, StaticCameraVideoWithWalkingPeopleHasNoCut) {
  const std::string path = std::string(MARRT_SOURCE_DIR) + "/../shared/data/video/vtest.avi";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "the test clip " << path << " is absent";
  cv::VideoCapture capture(path);
  ASSERT_TRUE(capture.isOpened()) << "cannot open " << path;
  std::vector<cv::Mat> frames;
  cv::Mat bgr;
  while (frames.size() < 200 && capture.read(bgr)) {
    cv::Mat gray;
    cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);
    frames.push_back(gray);
  }
  ASSERT_EQ(frames.size(), 200u);
  EXPECT_EQ(frames[0].cols, 768);
  EXPECT_EQ(frames[0].rows, 576);
  const CutSummary s = Detect(frames);
  std::printf("vtest.avi (200 frames): %zu cuts; NCC >= %.3f, distance <= %.3f\n", s.cuts.size(), s.min_ncc,
              s.max_distance);
  EXPECT_TRUE(s.cuts.empty());
}

TEST(ShotBoundaryDetectorTest, NormalisedCrossCorrelationOfKnownImages) {
  cv::Mat a(8, 8, CV_32F);
  cv::RNG rng(2);
  rng.fill(a, cv::RNG::UNIFORM, 0.0, 1.0);
  EXPECT_NEAR(NormalisedCrossCorrelation(a, a), 1.0, 1e-6);
  EXPECT_NEAR(NormalisedCrossCorrelation(a, 3.0 * a + 5.0), 1.0, 1e-5);  // gain and offset invariant
  EXPECT_NEAR(NormalisedCrossCorrelation(a, -a), -1.0, 1e-6);
  const cv::Mat flat(8, 8, CV_32F, cv::Scalar(4));
  EXPECT_EQ(NormalisedCrossCorrelation(flat, flat), 1.0);
  EXPECT_EQ(NormalisedCrossCorrelation(a, flat), 0.0);
}

TEST(ShotBoundaryDetectorTest, ResetForgetsThePreviousFrame) {
  ShotBoundaryDetector detector{ShotBoundaryDetectorOptions{}};
  const cv::Mat dark(48, 64, CV_8UC1, cv::Scalar(20));
  ASSERT_TRUE(detector.Process(dark).ok());
  detector.Reset();
  auto report = detector.Process(dark);
  ASSERT_TRUE(report.ok());
  EXPECT_TRUE(report->first_frame);
  EXPECT_FALSE(report->cut);
}

TEST(ShotBoundaryDetectorTest, RejectsBadOptionsAndImages) {
  ShotBoundaryDetectorOptions options;
  options.thumbnail_width = 4;
  EXPECT_EQ(ErrorField(options.Check()), "thumbnail_width");
  options = ShotBoundaryDetectorOptions{};
  options.histogram_bins = 1000;
  EXPECT_EQ(ErrorField(options.Check()), "histogram_bins");
  options = ShotBoundaryDetectorOptions{};
  options.max_ncc = 2.0;
  EXPECT_EQ(ErrorField(options.Check()), "max_ncc");
  options = ShotBoundaryDetectorOptions{};
  options.min_histogram_distance = -0.1;
  EXPECT_EQ(ErrorField(options.Check()), "min_histogram_distance");
  ShotBoundaryDetector detector{ShotBoundaryDetectorOptions{}};
  EXPECT_EQ(ErrorField(detector.Process(cv::Mat(4, 4, CV_16UC1)).status()), "image");
}

}  // namespace
}  // namespace marrt
