// The pipeline on the rendered drive (tools/synth/street_scene.h): a car camera, 1241x376 at
// 10 Hz, 1.5 m a frame on the straights and a 90-degree turn, with features streaming out at the
// image edges. Before a map exists the reference frame must survive that (re-detection into the
// emptied parts, renewal only when too few of its tracks remain), and every frame before the map
// gets a revised pose in one world frame: the first frame's. The sequence is rendered once.
#include <cstdio>
#include <optional>
#include <vector>

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "server/core/pipeline/tracking_pipeline.h"
#include "tools/eval/trajectory_metrics.h"
#include "tools/synth/synthetic_sequence.h"

namespace marrt {
namespace {

struct Drive {
  CameraIntrinsics intrinsics;
  std::vector<cv::Mat> gray;
  Trajectory ground_truth;
};

const Drive& RenderedDrive() {
  static const Drive* drive = [] {
    auto* d = new Drive;
    synth::SynthOptions so;
    so.scenario = "drive";
    so.frames = 51;
    so.width = 1241;
    so.height = 376;
    so.fps = 10.0;
    so.noise_sigma = 2.0;
    auto seq = synth::SyntheticSequence::Create(so);
    EXPECT_TRUE(seq.ok()) << seq.status();
    if (!seq.ok()) return d;
    d->intrinsics = (*seq)->intrinsics();
    d->ground_truth = (*seq)->GroundTruth();
    for (int i = 0; i < so.frames; ++i) {
      auto frame = (*seq)->Render(i);
      EXPECT_TRUE(frame.ok()) << frame.status();
      if (!frame.ok()) break;
      cv::Mat gray;
      cv::cvtColor(frame->image, gray, cv::COLOR_BGR2GRAY);
      d->gray.push_back(gray);
    }
    return d;
  }();
  return *drive;
}

struct DriveRun {
  std::vector<std::optional<Rigid3d>> newest;  // each frame's newest pose, live or revised
  int live = 0, renewals = 0, new_maps = 0;
  int map_from = -1;  // the frame the map initialised on
  Trajectory estimate, ground_truth;
};

DriveRun RunDrive(const PipelineOptions& options) {
  const Drive& drive = RenderedDrive();
  DriveRun run;
  run.newest.resize(drive.gray.size());
  auto pipeline = TrackingPipeline::Create(drive.intrinsics, options);
  EXPECT_TRUE(pipeline.ok()) << pipeline.status();
  if (!pipeline.ok()) return run;
  for (size_t i = 0; i < drive.gray.size(); ++i) {
    const FrameReport report = (*pipeline)->Process(drive.gray[i], drive.ground_truth[i].timestamp_s);
    if (report.note.find("took a new one") != std::string::npos) ++run.renewals;
    if (report.state == TrackingState::kNewMap) ++run.new_maps;
    if (run.map_from < 0 && report.has_pose && report.state != TrackingState::kRotationOnly) {
      run.map_from = static_cast<int>(i);
    }
    for (const RevisedPose& revised : report.revised_poses) run.newest[revised.sequence] = revised.world_from_cam;
    if (report.has_pose) {
      ++run.live;
      run.newest[i] = report.world_from_cam;
    } else if (run.map_from >= 0) {
      ADD_FAILURE() << "frame " << i << " has no pose after the map: " << report.note;
    }
  }
  for (size_t i = 0; i < run.newest.size(); ++i) {
    if (!run.newest[i]) continue;
    run.estimate.push_back({drive.ground_truth[i].timestamp_s, *run.newest[i]});
    run.ground_truth.push_back(drive.ground_truth[i]);
  }
  return run;
}

void ExpectEveryFramePosedAccurately(const DriveRun& run, const char* what) {
  const size_t frames = RenderedDrive().gray.size();
  ASSERT_EQ(run.estimate.size(), frames) << what << ": frames without a pose";
  auto report = eval::EvaluateTrajectory(run.ground_truth, run.estimate);
  ASSERT_TRUE(report.ok()) << report.status();
  std::printf("%s: map from frame %d after %d reference renewals, %d of %zu posed live, ATE %.3f %% of the path\n",
              what, run.map_from, run.renewals, run.live, frames, report->ate_sim3_percent_of_path);
  EXPECT_LE(report->ate_sim3_percent_of_path, 0.5) << eval::ToJson(*report);
  EXPECT_EQ(run.new_maps, 0) << "one world frame";
  // The first frame founded the world frame: its pose is the origin (as PnP on its tracks finds
  // it, in units of the first baseline), however the map was made.
  ASSERT_TRUE(run.newest[0].has_value());
  EXPECT_LT(run.newest[0]->translation.norm(), 1e-3);
  EXPECT_LT(Eigen::AngleAxisd(run.newest[0]->rotation).angle(), 1e-4);
}

TEST(Drive, EveryFrameIsPosedThroughTheTurn) {
  const DriveRun run = RunDrive(PipelineOptions());
  ExpectEveryFramePosedAccurately(run, "default options");
  EXPECT_LE(run.map_from, 2);
}

// An initialiser that waits for a wider baseline and a reference that wants more of its tracks:
// the reference is renewed while the features it started with leave the view (26 times here),
// and the map comes only at frame 37, past the turn, from a late reference. The frames before it
// still get their poses, in the first frame's world: the older ones by points triangulated from
// the frames revised before them (window_reviser.h); with the map's points alone 28 of the 51
// frames had a pose.
TEST(Drive, FramesBeforeALateMapAreRevisedInTheFirstFramesWorld) {
  PipelineOptions options;
  options.initializer.min_parallax_deg = 3.0;
  options.min_init_reference_tracks = 200;
  const DriveRun run = RunDrive(options);
  EXPECT_GE(run.map_from, 20);
  EXPECT_GE(run.renewals, 10);
  ExpectEveryFramePosedAccurately(run, "min_parallax_deg 3, 200 reference tracks");
}

}  // namespace
}  // namespace marrt
