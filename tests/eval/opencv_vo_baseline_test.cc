// The OpenCV-only baseline that marrt-bench tracking and the real-data harness compare against
// is an honest tracker: it tracks a rendered orbit with a small trajectory error, refuses to
// initialise from pure rotation, and repeats itself exactly.
#include "tools/eval/opencv_vo_baseline.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "tools/eval/tracker_adapters.h"
#include "tools/eval/tracker_run.h"
#include "tools/eval/trajectory_metrics.h"
#include "tools/synth/synthetic_sequence.h"

namespace marrt::eval {
namespace {

struct Rendered {
  std::vector<cv::Mat> gray;
  std::vector<double> stamps;
  Trajectory ground_truth;
  CameraIntrinsics camera;
};

Rendered Render(const std::string& scenario, int frames) {
  synth::SynthOptions so;
  so.scenario = scenario;
  so.frames = frames;
  Rendered r;
  auto seq = synth::SyntheticSequence::Create(so);
  EXPECT_TRUE(seq.ok()) << seq.status();
  if (!seq.ok()) return r;
  r.camera = (*seq)->intrinsics();
  r.ground_truth = (*seq)->GroundTruth();
  for (int i = 0; i < frames; ++i) {
    auto f = (*seq)->Render(i);
    EXPECT_TRUE(f.ok()) << f.status();
    if (!f.ok()) break;
    cv::Mat g;
    cv::cvtColor(f->image, g, cv::COLOR_BGR2GRAY);
    r.gray.push_back(g);
    r.stamps.push_back(f->timestamp_s);
  }
  return r;
}

TrackerRun RunBaseline(const Rendered& r) {
  auto baseline = OpenCvVoBaseline::Create(r.camera, BaselineOptionsLike(PipelineOptions()));
  EXPECT_TRUE(baseline.ok()) << baseline.status();
  if (!baseline.ok()) return {};
  auto run = RunTracker(
      TrackWith(baseline->get()), [&](int i) -> absl::StatusOr<cv::Mat> { return r.gray[i]; },
      [&](int i) { return r.stamps[i]; }, static_cast<int>(r.gray.size()));
  EXPECT_TRUE(run.ok()) << run.status();
  return run.ok() ? *run : TrackerRun();
}

TEST(OpenCvVoBaseline, TracksARenderedOrbitAccuratelyAndRepeatsItself) {
  const Rendered r = Render("orbit", 60);
  ASSERT_EQ(r.gray.size(), 60u);
  const TrackerRun run = RunBaseline(r);
  ASSERT_GE(run.first_pose_index, 0) << "never initialised";
  EXPECT_LE(run.first_pose_index, 10);
  auto report = EvaluateTrajectory(r.ground_truth, run.estimate);
  ASSERT_TRUE(report.ok()) << report.status();
  std::printf("baseline on orbit (60 frames): %s\n", ToJson(*report).c_str());
  EXPECT_GE(report->tracked_fraction, 0.85);
  EXPECT_LE(report->ate_sim3_percent_of_path, 2.0);

  const TrackerRun again = RunBaseline(r);
  ASSERT_EQ(again.estimate.size(), run.estimate.size());
  for (size_t i = 0; i < run.estimate.size(); ++i) {
    EXPECT_EQ(again.estimate[i].world_from_cam.translation, run.estimate[i].world_from_cam.translation) << i;
  }
}

TEST(OpenCvVoBaseline, PureRotationNeverInitialises) {
  const Rendered r = Render("rotation", 30);
  const TrackerRun run = RunBaseline(r);
  EXPECT_EQ(run.first_pose_index, -1) << "a pose from a rotation-only sequence: " << run.notes.back();
}

TEST(OpenCvVoBaseline, RefusesADistortedCameraAndBadOptions) {
  CameraIntrinsics k = synth::SynthIntrinsics(640, 480);
  k.distortion = {0.1, 0, 0, 0};
  EXPECT_FALSE(OpenCvVoBaseline::Create(k, OpenCvVoOptions()).ok());
  OpenCvVoOptions o;
  o.window_px = 20;
  auto bad = OpenCvVoBaseline::Create(synth::SynthIntrinsics(640, 480), o);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(std::string(bad.status().message()).find("window_px"), std::string::npos);
}

}  // namespace
}  // namespace marrt::eval
