// Tracking through a distorted lens (RaR, thesis 4.1.3): a rendered orbit seen through a known
// barrel lens (tools/synth/lens_distortion.h, up to ~15 px at the corners) is tracked to the
// ground truth both with whole-frame undistortion (undistort_frames: frames remapped once per
// frame, pinhole tracking) and with the default feature-point undistortion. Tracking the same
// frames as if the lens were a pinhole shows what undoing the distortion is worth: a larger
// frame-to-frame error (RPE).
#include <gtest/gtest.h>

#include <iostream>
#include <string>

#include "server/core/pipeline/tracking_pipeline.h"
#include "tools/eval/tracker_adapters.h"
#include "tools/eval/tracker_run.h"
#include "tools/eval/trajectory_metrics.h"
#include "tools/synth/lens_distortion.h"

namespace marrt {
namespace {

const synth::DistortedSequence& Orbit() {
  static const synth::DistortedSequence* sequence = [] {
    synth::SynthOptions so;
    so.scenario = "orbit";
    so.frames = 60;
    so.width = 400;
    so.height = 300;
    auto s = synth::RenderDistortedSequence(so, 320, 240);
    EXPECT_TRUE(s.ok()) << s.status();
    return new synth::DistortedSequence(s.ok() ? std::move(*s) : synth::DistortedSequence());
  }();
  return *sequence;
}

// At 320x240 the first frames wait for parallax (about 7 of the 60) and get their poses revised
// once the map initialises; every later one has a pose.
constexpr double kMinTrackedFraction = 0.95;

struct TrackedRun {
  eval::TrajectoryReport report;
  int lost_after_init = 0;
  int64_t rar_micros = 0;  // summed over the frames
  int rar_frames = 0;
};

TrackedRun Track(const CameraIntrinsics& camera, bool undistort_frames) {
  const synth::DistortedSequence& seq = Orbit();
  TrackedRun run;
  PipelineOptions options;
  options.preprocess.undistort_frames = undistort_frames;
  auto pipeline = TrackingPipeline::Create(camera, options);
  EXPECT_TRUE(pipeline.ok()) << pipeline.status();
  if (!pipeline.ok()) return run;
  EXPECT_EQ((*pipeline)->intrinsics().HasDistortion(), camera.HasDistortion() && !undistort_frames)
      << "the tracker must see the camera of the frames it is given";
  auto tracked = eval::RunTracker(
      eval::TrackWith(pipeline->get()),
      [&](int i) -> absl::StatusOr<cv::Mat> {
        if (i >= static_cast<int>(seq.gray.size())) return absl::OutOfRangeError("end");
        return seq.gray[i];
      },
      [&](int i) { return seq.timestamps_s[i]; }, static_cast<int>(seq.gray.size()));
  EXPECT_TRUE(tracked.ok()) << tracked.status();
  if (!tracked.ok()) return run;
  bool mapped = false;
  for (int i = 0; i < tracked->frames; ++i) {
    for (const StageTiming& t : tracked->stage_timings[i].entries()) {
      if (t.stage == "rar") {
        run.rar_micros += t.micros;
        ++run.rar_frames;
      }
    }
    if (tracked->has_pose[i] && tracked->states[i] != "ROTATION_ONLY") mapped = true;
    if (mapped && !tracked->has_pose[i]) ++run.lost_after_init;
  }
  // The newest pose of each frame: those before the map are revised in it.
  const Trajectory& estimate = tracked->estimate;
  auto report = eval::EvaluateTrajectory(seq.ground_truth, estimate);
  EXPECT_TRUE(report.ok()) << report.status();
  if (report.ok()) run.report = *report;
  return run;
}

// One test, three runs over the same rendering (rendering is the slow part; each test of a
// binary runs in its own process under ctest).
TEST(DistortedTracking, BothUndistortionsRecoverTheTrajectoryAndIgnoringTheLensDoesWorse) {
  ASSERT_EQ(Orbit().gray.size(), 60u);
  const TrackedRun frames = Track(Orbit().camera, /*undistort_frames=*/true);
  std::cout << "whole-frame undistortion: " << eval::ToJson(frames.report) << "; rar mean "
            << (frames.rar_frames > 0 ? frames.rar_micros / frames.rar_frames : 0) << " us/frame\n";
  EXPECT_EQ(frames.rar_frames, 60) << "every frame is undistorted and timed";
  EXPECT_EQ(frames.lost_after_init, 0);
  EXPECT_GE(frames.report.tracked_fraction, kMinTrackedFraction);
  EXPECT_LE(frames.report.ate_sim3_percent_of_path, 2.0) << eval::ToJson(frames.report);

  const TrackedRun points = Track(Orbit().camera, /*undistort_frames=*/false);
  std::cout << "point undistortion: " << eval::ToJson(points.report) << "\n";
  EXPECT_EQ(points.rar_frames, 0);
  EXPECT_EQ(points.lost_after_init, 0);
  EXPECT_GE(points.report.tracked_fraction, kMinTrackedFraction);
  EXPECT_LE(points.report.ate_sim3_percent_of_path, 2.0) << eval::ToJson(points.report);

  CameraIntrinsics pinhole = Orbit().camera;
  pinhole.distortion.clear();
  const TrackedRun ignored = Track(pinhole, /*undistort_frames=*/true);  // nothing to undistort: no rar
  std::cout << "lens ignored: " << eval::ToJson(ignored.report) << "\n";
  EXPECT_EQ(ignored.rar_frames, 0);
  // What the lens costs shows frame to frame: local bundle adjustment bends a trajectory
  // tracked through a barrel lens back toward the truth as a whole (ATE 0.20 % of the path,
  // against 0.17 % and 0.22 % undistorted), but its relative motion stays wrong: RPE 2.6 mm a
  // frame against 1.4 and 1.5 mm.
  EXPECT_GT(ignored.report.ate_sim3.rmse, frames.report.ate_sim3.rmse);
  EXPECT_GT(ignored.report.rpe_translation_rmse, 1.3 * frames.report.rpe_translation_rmse);
  EXPECT_GT(ignored.report.rpe_translation_rmse, 1.3 * points.report.rpe_translation_rmse);
}

}  // namespace
}  // namespace marrt
