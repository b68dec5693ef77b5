// RunTracker's bookkeeping and the order statistics the tracking figures quote.
#include "tools/eval/tracker_run.h"

#include <cmath>

#include <gtest/gtest.h>

namespace marrt::eval {
namespace {

TEST(Summarize, PercentilesAreByNearestRank) {
  std::vector<double> ms;
  for (int i = 100; i >= 1; --i) ms.push_back(i);  // 1..100, unsorted
  const TimeSummary s = Summarize(ms);
  EXPECT_EQ(s.count, 100);
  EXPECT_EQ(s.median, 50);
  EXPECT_EQ(s.p90, 90);
  EXPECT_EQ(s.p99, 99);
  EXPECT_EQ(s.max, 100);
  EXPECT_DOUBLE_EQ(s.mean, 50.5);
  // 120 frames: the p99 is the 119th smallest, i.e. the second slowest.
  std::vector<double> frames(120, 1.0);
  frames[7] = 30.0;
  frames[8] = 20.0;
  EXPECT_EQ(Summarize(frames).p99, 20.0);
  EXPECT_EQ(Summarize(frames).max, 30.0);
}

TEST(Summarize, EmptyIsNan) {
  const TimeSummary s = Summarize({});
  EXPECT_EQ(s.count, 0);
  EXPECT_TRUE(std::isnan(s.median));
  EXPECT_TRUE(std::isnan(s.p99));
}

TEST(SummarizeStages, KeepsFirstSeenOrderAndCountsOnlyFramesAStageRanOn) {
  std::vector<StageTimings> frames(3);
  frames[0].Add("pyramid", 1000);
  frames[1].Add("pyramid", 3000);
  frames[1].Add("init", 9000);
  frames[2].Add("pyramid", 2000);
  const std::vector<StageSummary> s = SummarizeStages(frames);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[0].stage, "pyramid");
  EXPECT_EQ(s[0].ms.count, 3);
  EXPECT_DOUBLE_EQ(s[0].ms.median, 2.0);
  EXPECT_EQ(s[1].stage, "init");
  EXPECT_EQ(s[1].ms.count, 1);
  EXPECT_DOUBLE_EQ(s[1].ms.median, 9.0);
}

TEST(PerFrameMinimum, TakesEachFramesLeastDisturbedTime) {
  const std::vector<double> m = PerFrameMinimum({{3, 1, 5}, {2, 4, 6}, {9, 9, 1}});
  EXPECT_EQ(m, (std::vector<double>{2, 1, 1}));
}

// Frames 0..n-1 whose pixels hold their own index; OutOfRange after them.
FrameFunction NumberedFrames(int n) {
  return [n](int i) -> absl::StatusOr<cv::Mat> {
    if (i >= n) return absl::OutOfRangeError("end");
    return cv::Mat(4, 4, CV_8UC1, cv::Scalar(i));
  };
}

TEST(RunTracker, RecordsPosesFromTheFirstPoseOnAndStopsAtOutOfRange) {
  const TrackFunction track = [](const cv::Mat& gray, double) {
    TrackedFrame f;
    f.has_pose = gray.at<unsigned char>(0, 0) >= 2;
    f.world_from_cam.translation.x() = gray.at<unsigned char>(0, 0);
    f.timings.Add("work", 5);
    f.state = f.has_pose ? "TRACKING" : "INITIALIZING";
    return f;
  };
  const FrameFunction frame = NumberedFrames(5);
  auto run = RunTracker(
      track, frame, [](int i) { return 0.1 * i; }, 100);
  ASSERT_TRUE(run.ok()) << run.status();
  EXPECT_EQ(run->frames, 5);
  EXPECT_EQ(run->first_pose_index, 2);
  EXPECT_DOUBLE_EQ(run->first_pose_time_s, 0.2);
  ASSERT_EQ(run->estimate.size(), 3u);
  EXPECT_DOUBLE_EQ(run->estimate[0].timestamp_s, 0.2);
  EXPECT_DOUBLE_EQ(run->estimate[2].world_from_cam.translation.x(), 4.0);
  EXPECT_EQ(run->frame_ms.size(), 5u);
  EXPECT_EQ(run->states[1], "INITIALIZING");
  ASSERT_EQ(run->stage_timings.size(), 5u);
  EXPECT_EQ(run->stage_timings[4].entries().at(0).micros, 5);
}

// A tracker that poses frames 0 and 1 only once frame 3 initialises its map, and revises frame 2's
// live pose: the trajectory holds the newest pose of each frame, the live one only what was sent.
TEST(RunTracker, RevisedPosesReplaceOrAddToTheLiveOnes) {
  const TrackFunction track = [](const cv::Mat& gray, double) {
    const int i = gray.at<unsigned char>(0, 0);
    TrackedFrame f;
    f.has_pose = i >= 2;
    f.world_from_cam.translation.x() = i;
    if (i == 3) {
      for (int back = 1; back <= 3; ++back) {
        Rigid3d revised;
        revised.translation.x() = 10 + i - back;
        f.revised.push_back({back, revised});
      }
    }
    return f;
  };
  const FrameFunction frame = NumberedFrames(5);
  auto run = RunTracker(
      track, frame, [](int i) { return 0.1 * i; }, 100);
  ASSERT_TRUE(run.ok()) << run.status();
  ASSERT_EQ(run->live_estimate.size(), 3u);
  ASSERT_EQ(run->estimate.size(), 5u);
  EXPECT_EQ(run->revised_frames, 3);
  const double expected_x[] = {10, 11, 12, 3, 4};
  for (int i = 0; i < 5; ++i) {
    EXPECT_DOUBLE_EQ(run->estimate[i].timestamp_s, 0.1 * i);
    EXPECT_DOUBLE_EQ(run->estimate[i].world_from_cam.translation.x(), expected_x[i]) << i;
    ASSERT_TRUE(run->poses[i].has_value());
  }
  EXPECT_DOUBLE_EQ(run->live_estimate[0].world_from_cam.translation.x(), 2.0);
  EXPECT_EQ(run->first_pose_index, 2) << "the first live pose";
}

TEST(RunTracker, PassesOnAFrameError) {
  const TrackFunction track = [](const cv::Mat&, double) { return TrackedFrame(); };
  const FrameFunction frame = [](int i) -> absl::StatusOr<cv::Mat> {
    if (i == 2) return absl::NotFoundError("cannot read frame 2");
    return cv::Mat(4, 4, CV_8UC1, cv::Scalar(0));
  };
  auto run = RunTracker(
      track, frame, [](int) { return 0.0; }, 10);
  EXPECT_EQ(run.status().code(), absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace marrt::eval
