// The whole pipeline core on rendered sequences with exact ground truth: it initialises from
// parallax, tracks every frame after that, and its trajectory matches the ground truth after
// Sim(3) alignment. No gRPC here: this is the core as the service runs it.
#include "server/core/pipeline/tracking_pipeline.h"

#include <chrono>
#include <cstdio>
#include <functional>
#include <optional>

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "tools/eval/trajectory_metrics.h"
#include "tools/synth/synthetic_sequence.h"

namespace marrt {
namespace {

struct RunResult {
  Trajectory estimate;       // the newest pose of each frame: live, or revised once the map exists
  Trajectory live_estimate;  // the poses reported on the frames themselves
  Trajectory ground_truth;
  int first_pose_index = -1;
  int map_from = -1;  // the first frame with a map pose (not ROTATION_ONLY)
  std::vector<std::string> states;
  int culled_points = 0;
};

RunResult RunScenario(const std::string& scenario, int frames, uint64_t seed, double noise_sigma = 0.0, int width = 640,
                      int height = 480, const std::function<void(synth::SynthOptions*)>& degrade = nullptr) {
  synth::SynthOptions so;
  so.scenario = scenario;
  so.frames = frames;
  so.seed = seed;
  so.noise_sigma = noise_sigma;
  so.width = width;
  so.height = height;
  if (degrade) degrade(&so);
  auto seq = synth::SyntheticSequence::Create(so);
  EXPECT_TRUE(seq.ok()) << seq.status();
  RunResult result;
  if (!seq.ok()) return result;
  auto pipeline = TrackingPipeline::Create((*seq)->intrinsics(), PipelineOptions());
  EXPECT_TRUE(pipeline.ok()) << pipeline.status();
  result.ground_truth = (*seq)->GroundTruth();
  std::vector<std::optional<Rigid3d>> newest(frames);
  for (int i = 0; i < (*seq)->num_frames(); ++i) {
    auto frame = (*seq)->Render(i);
    EXPECT_TRUE(frame.ok()) << frame.status();
    if (!frame.ok()) break;
    cv::Mat gray;
    cv::cvtColor(frame->image, gray, cv::COLOR_BGR2GRAY);
    const FrameReport report = (*pipeline)->Process(gray, frame->timestamp_s);
    EXPECT_EQ(report.sequence, static_cast<uint64_t>(i));
    result.states.push_back(TrackingStateName(report.state));
    result.culled_points += report.culled_points;
    if (report.has_pose) {
      if (result.first_pose_index < 0) result.first_pose_index = i;
      if (result.map_from < 0 && report.state != TrackingState::kRotationOnly) result.map_from = i;
      result.live_estimate.push_back({frame->timestamp_s, report.world_from_cam});
      newest[i] = report.world_from_cam;
    } else if (result.map_from >= 0) {
      ADD_FAILURE() << "frame " << i << " lost after initialisation: " << TrackingStateName(report.state) << " "
                    << report.note;
    }
    for (const RevisedPose& revised : report.revised_poses) {
      EXPECT_LT(revised.sequence, report.sequence);
      if (revised.sequence < report.sequence) newest[revised.sequence] = revised.world_from_cam;
    }
  }
  for (size_t i = 0; i < newest.size() && i < result.ground_truth.size(); ++i) {
    if (newest[i]) result.estimate.push_back({result.ground_truth[i].timestamp_s, *newest[i]});
  }
  return result;
}

TEST(TrackingPipeline, OrbitIsTrackedAccurately) {
  const RunResult r = RunScenario("orbit", 90, 1);
  ASSERT_GE(r.map_from, 0) << "never initialised";
  EXPECT_LE(r.map_from, 8);
  auto report = eval::EvaluateTrajectory(r.ground_truth, r.estimate);
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_GE(report->tracked_fraction, 0.9);
  EXPECT_LE(report->ate_sim3_percent_of_path, 2.0) << eval::ToJson(*report);
}

// A camera that only turns never gets a map, but every frame gets its orientation
// (ROTATION_ONLY) with the position held at the first frame's, the world origin.
TEST(TrackingPipeline, PureRotationIsTrackedAsRotationOnly) {
  const RunResult r = RunScenario("rotation", 30, 1);
  EXPECT_EQ(r.map_from, -1) << "a map from a rotation-only sequence";
  EXPECT_EQ(r.first_pose_index, 0);
  for (size_t i = 0; i < r.states.size(); ++i) EXPECT_EQ(r.states[i], "ROTATION_ONLY") << "frame " << i;
  ASSERT_EQ(r.live_estimate.size(), 30u);
  for (const StampedPose& p : r.live_estimate) EXPECT_EQ(p.world_from_cam.translation.norm(), 0.0);
  auto report = eval::EvaluateTrajectory(r.ground_truth, r.estimate);
  ASSERT_TRUE(report.ok()) << report.status();
  // Measured: 0.007 deg RMS over 120 frames at 640x480 (marrt-bench tracking --scenario rotation).
  EXPECT_LE(report->ate_rotation_deg.max, 0.1) << eval::ToJson(*report);
}

// The accuracy bar on every rendered path, with sensor noise: at least 98 % of the
// frames get a pose (live, or revised once the map initialised) and the ATE after Sim(3) is at
// most 0.5 % of the path (rotation: no path; its orientation error instead).
class ScenarioAccuracy : public ::testing::TestWithParam<const char*> {};

TEST_P(ScenarioAccuracy, NinetyEightPercentTrackedWithinHalfAPercentOfThePath) {
  const std::string scenario = GetParam();
  const RunResult r = RunScenario(scenario, 120, 1, /*noise_sigma=*/4.0, 320, 240);
  auto report = eval::EvaluateTrajectory(r.ground_truth, r.estimate);
  ASSERT_TRUE(report.ok()) << report.status();
  std::printf("%s: %d of 120 posed (%zu live), ATE %.3f %% of the path, orientation %.3f deg RMS, %d points culled\n",
              scenario.c_str(), report->matched, r.live_estimate.size(), report->ate_sim3_percent_of_path,
              report->ate_rotation_deg.rmse, r.culled_points);
  EXPECT_GE(report->tracked_fraction, 0.98) << eval::ToJson(*report);
  if (scenario == "rotation") {
    EXPECT_LE(report->ate_rotation_deg.max, 0.2) << eval::ToJson(*report);
  } else {
    EXPECT_LE(report->ate_sim3_percent_of_path, 0.5) << eval::ToJson(*report);
  }
}

INSTANTIATE_TEST_SUITE_P(RenderedPaths, ScenarioAccuracy,
                         ::testing::Values("orbit", "handheld", "forward", "rotation"));

// Footage-like degradations (tools/synth): rows exposed for half the frame interval (motion blur
// along the motion), auto-exposure swinging the gain within 1.25x, read noise of 2 grey levels.
// Every frame keeps a pose and the trajectory stays within twice the clean run's error. (A rolling
// shutter is left out: on handheld, read over 70 % of the interval, it takes ATE from 0.28 % to
// 0.98 % with a global-shutter model; camera/rolling_shutter.h and docs/tracking.md.)
class DegradedFootage : public ::testing::TestWithParam<const char*> {};

TEST_P(DegradedFootage, EveryFramePosedWithinTwiceTheCleanError) {
  const std::string scenario = GetParam();
  const RunResult clean = RunScenario(scenario, 90, 1, 0.0, 320, 240);
  const RunResult degraded = RunScenario(scenario, 90, 1, 0.0, 320, 240, [](synth::SynthOptions* so) {
    synth::ApplyFootageDegradations(so);
    so->shutter.readout = 0.0;
    so->shutter.samples = 5;  // renders a frame (the suite's time: 9 in marrt-bench --footage)
  });
  auto clean_report = eval::EvaluateTrajectory(clean.ground_truth, clean.estimate);
  auto report = eval::EvaluateTrajectory(degraded.ground_truth, degraded.estimate);
  ASSERT_TRUE(clean_report.ok() && report.ok());
  std::printf("%s degraded: %d of 90 posed, ATE %.3f %% of the path (clean %.3f %%)\n", scenario.c_str(),
              report->matched, report->ate_sim3_percent_of_path, clean_report->ate_sim3_percent_of_path);
  EXPECT_GE(report->tracked_fraction, 0.98) << eval::ToJson(*report);
  EXPECT_LE(report->ate_sim3_percent_of_path, 2.0 * clean_report->ate_sim3_percent_of_path) << eval::ToJson(*report);
}

// Handheld passes too (0.349 % against 0.357 % clean) but renders slowly with a shutter (2.7 min
// here); it is measured with marrt-bench tracking --footage instead (docs/tracking.md).
INSTANTIATE_TEST_SUITE_P(RenderedPaths, DegradedFootage, ::testing::Values("orbit", "forward"));

TEST(TrackingPipeline, ResetStartsOver) {
  synth::SynthOptions so;
  so.frames = 20;
  auto seq = synth::SyntheticSequence::Create(so);
  ASSERT_TRUE(seq.ok());
  auto pipeline = TrackingPipeline::Create((*seq)->intrinsics(), PipelineOptions());
  ASSERT_TRUE(pipeline.ok());
  bool had_pose = false;
  for (int i = 0; i < 20; ++i) {
    auto frame = (*seq)->Render(i);
    ASSERT_TRUE(frame.ok());
    cv::Mat gray;
    cv::cvtColor(frame->image, gray, cv::COLOR_BGR2GRAY);
    had_pose |= (*pipeline)->Process(gray, frame->timestamp_s).has_pose;
  }
  ASSERT_TRUE(had_pose);
  (*pipeline)->Reset();
  auto frame = (*seq)->Render(0);
  ASSERT_TRUE(frame.ok());
  cv::Mat gray;
  cv::cvtColor(frame->image, gray, cv::COLOR_BGR2GRAY);
  // A fresh world frame: the first frame is its origin, with no map yet.
  const FrameReport report = (*pipeline)->Process(gray, 0.0);
  EXPECT_EQ(report.state, TrackingState::kRotationOnly);
  ASSERT_TRUE(report.has_pose);
  EXPECT_EQ(report.world_from_cam.translation.norm(), 0.0);
  EXPECT_EQ(report.world_from_cam.rotation.angularDistance(Eigen::Quaterniond::Identity()), 0.0);
  EXPECT_EQ(report.map_points, 0);
}

TEST(TrackingPipeline, CreateRefusesBadIntrinsics) {
  CameraIntrinsics cam;
  cam.width = 640;
  cam.height = 480;
  cam.fx = std::nan("");
  cam.fy = 500;
  cam.cx = 320;
  cam.cy = 240;
  auto pipeline = TrackingPipeline::Create(cam, PipelineOptions());
  ASSERT_FALSE(pipeline.ok());
  EXPECT_NE(std::string(pipeline.status().message()).find("camera.fx"), std::string::npos);
}

}  // namespace
}  // namespace marrt

namespace marrt {
namespace {

// Two rendered shots joined: the cut is found at the join, the map restarts there, and the
// second shot initialises as NEW_MAP and is tracked.
TEST(TrackingPipeline, ShotBoundaryStartsANewMap) {
  synth::SynthOptions first, second;
  first.frames = second.frames = 24;
  first.width = second.width = 320;
  first.height = second.height = 240;
  second.scenario = "forward";
  second.seed = 7;
  auto a = synth::SyntheticSequence::Create(first);
  auto b = synth::SyntheticSequence::Create(second);
  ASSERT_TRUE(a.ok() && b.ok());
  PipelineOptions options;
  options.preprocess.detect_shot_boundaries = true;
  auto pipeline = TrackingPipeline::Create((*a)->intrinsics(), options);
  ASSERT_TRUE(pipeline.ok()) << pipeline.status();
  std::vector<int> cuts;
  int new_map_at = -1, poses_after = 0;
  for (int i = 0; i < 48; ++i) {
    auto frame = i < 24 ? (*a)->Render(i) : (*b)->Render(i - 24);
    ASSERT_TRUE(frame.ok());
    cv::Mat gray;
    cv::cvtColor(frame->image, gray, cv::COLOR_BGR2GRAY);
    const FrameReport report = (*pipeline)->Process(gray, i / 30.0);
    if (report.shot_boundary) cuts.push_back(i);
    if (report.state == TrackingState::kNewMap && new_map_at < 0) new_map_at = i;
    if (i >= 24 && report.has_pose) ++poses_after;
  }
  EXPECT_EQ(cuts, std::vector<int>{24});
  EXPECT_GT(new_map_at, 24);
  EXPECT_GE(poses_after, 14);
}

}  // namespace
}  // namespace marrt

namespace marrt {
namespace {

// SCal on rendered sequences: after a few dozen tracked frames the client gives a
// metric reference (or gives it at the open, apply_at < 0); the map becomes metric (the
// trajectory needs no scale to match the ground truth in metres from then on) and every later
// response says so. The trajectory is what a client holds: the newest pose of each frame, live
// or revised, and the poses reported before the unit changed are re-expressed in it.
struct MetricRun {
  bool applied = false;
  std::string description;
  int metric_frames = 0, posed_after = 0;
  int reexpressed = 0;  // revised poses of frames posed before, sent when the unit changed
  Trajectory estimate, ground_truth;
};

MetricRun RunWithScale(
    const std::function<ScaleReference(const synth::SyntheticSequence&, const synth::SynthFrame&)>& make,
    const std::string& scenario, int apply_at, int frames = 60, bool anchored = false) {
  synth::SynthOptions so;
  so.scenario = scenario;
  so.frames = frames;
  so.seed = 3;
  auto seq = synth::SyntheticSequence::Create(so);
  EXPECT_TRUE(seq.ok()) << seq.status();
  MetricRun run;
  if (!seq.ok()) return run;
  PipelineOptions options;
  options.anchor.enabled = anchored;
  if (apply_at < 0) {
    auto first = (*seq)->Render(0);
    EXPECT_TRUE(first.ok());
    if (!first.ok()) return run;
    options.scale_reference = make(**seq, *first);
  }
  auto pipeline = TrackingPipeline::Create((*seq)->intrinsics(), options);
  EXPECT_TRUE(pipeline.ok()) << pipeline.status();
  const Trajectory truth = (*seq)->GroundTruth();
  std::vector<std::optional<Rigid3d>> newest(so.frames);
  for (int i = 0; i < so.frames; ++i) {
    auto frame = (*seq)->Render(i);
    EXPECT_TRUE(frame.ok());
    if (!frame.ok()) break;
    cv::Mat gray;
    cv::cvtColor(frame->image, gray, cv::COLOR_BGR2GRAY);
    const FrameReport report = (*pipeline)->Process(gray, frame->timestamp_s);
    if (i == apply_at) {
      EXPECT_TRUE(report.has_pose) << report.note;
      EXPECT_FALSE(report.scale_is_metric);
      const TrackingPipeline::ScaleOutcome outcome = (*pipeline)->SetScaleReference(make(**seq, *frame));
      EXPECT_TRUE(outcome.status.ok()) << outcome.status;
      run.applied = outcome.applied;
      run.description = outcome.scale.description;
    }
    if (apply_at < 0 && report.map_rescaled_by > 0.0 && !run.applied) {
      run.applied = true;
      run.description = report.scale_note;
    }
    for (const RevisedPose& revised : report.revised_poses) {
      run.reexpressed += newest[revised.sequence].has_value();
      newest[revised.sequence] = revised.world_from_cam;
    }
    if (report.has_pose) newest[i] = report.world_from_cam;
    if (i > apply_at && report.has_pose && run.applied) {
      ++run.posed_after;
      run.metric_frames += report.scale_is_metric;
    }
  }
  for (int i = 0; i < so.frames; ++i) {
    if (!newest[i]) continue;
    run.estimate.push_back({truth[i].timestamp_s, *newest[i]});
    run.ground_truth.push_back(truth[i]);
  }
  return run;
}

void ExpectMetric(const MetricRun& run, double max_scale_error) {
  ASSERT_TRUE(run.applied);
  EXPECT_EQ(run.metric_frames, run.posed_after);
  ASSERT_GE(run.estimate.size(), 20u);
  auto report = eval::EvaluateTrajectory(run.ground_truth, run.estimate);
  ASSERT_TRUE(report.ok()) << report.status();
  // Metres in, metres out: the similarity that best aligns the trajectories has unit scale, and
  // the poses reported before the unit changed were sent again in it (one trajectory, not two).
  EXPECT_NEAR(report->sim3_scale, 1.0, max_scale_error) << run.description << "\n" << eval::ToJson(*report);
  EXPECT_LT(report->ate_sim3_percent_of_path, 0.2) << eval::ToJson(*report);
  std::printf("%s -> sim3 scale %.4f, ATE SE(3) rmse %.4f m, ATE %.3f %% of the path, %d poses re-expressed\n",
              run.description.c_str(), report->sim3_scale, report->ate_se3.rmse, report->ate_sim3_percent_of_path,
              run.reexpressed);
}

// The ground plane fitted to one frame's map points tilts a little from frame to frame, and the
// scale with it: given at frames 20..32 of this run, one frame's judgement put the sim3 scale at
// 0.999..1.037 (1.037 at frame 25). The median of the judgements on the next 30 frames takes it
// to 1.015 here (and 1.013 in the next test); what remains is a bias of about 1 % shared by the
// judgements (the camera bobs 1.5 cm about the height given, 1.494 m here, mean 1.500 m over the
// frames judged), hence 1.5 %. KLT's drift on the floor's growing patches puts the far floor
// about 1 % too close; anchored tracks take it out (CameraHeightWithAnchoredTracks...).
TEST(TrackingPipeline, CameraHeightMakesTheMapMetric) {
  ExpectMetric(RunWithScale(
                   [](const synth::SyntheticSequence&, const synth::SynthFrame& frame) {
                     return ScaleReference{CameraHeightReference{frame.world_from_cam.translation.z()}};  // floor z = 0
                   },
                   "forward", 25),
               0.015);
}

// The height given at the open, as `marrt-client --scale-height` does: it applies on the frame the
// map initialises, and the frames before it (revised poses in the first baseline's unit) are sent
// again in metres. Before they were, this run's trajectory had two units: ATE 3.2 % of the path.
TEST(TrackingPipeline, CameraHeightAtTheOpenReexpressesEveryPose) {
  const MetricRun run = RunWithScale(
      [](const synth::SyntheticSequence&, const synth::SynthFrame&) {
        return ScaleReference{CameraHeightReference{1.5}};  // the forward path's mean height
      },
      "forward", -1);
  EXPECT_GT(run.reexpressed, 10);
  ExpectMetric(run, 0.015);
}

// The same with anchored tracks (track/anchored_refiner.h): each track aligned against its birth
// patch, so its error does not add up as the floor's patches grow. Measured: sim3 scale 1.0057
// (1.0127 with KLT alone, above), within the 1 % the issue asks for.
TEST(TrackingPipeline, CameraHeightWithAnchoredTracksIsWithinOnePercent) {
  const MetricRun run =
      RunWithScale([](const synth::SyntheticSequence&,
                      const synth::SynthFrame&) { return ScaleReference{CameraHeightReference{1.5}}; },
                   "forward", -1, 60, /*anchored=*/true);
  EXPECT_GT(run.reexpressed, 10);
  ExpectMetric(run, 0.01);
}

TEST(TrackingPipeline, KnownDistanceMakesTheMapMetric) {
  ExpectMetric(RunWithScale(
                   [](const synth::SyntheticSequence& seq, const synth::SynthFrame& frame) {
                     // Two pixels left and right of the centre; their true distance from the rendered scene.
                     const Eigen::Vector2d a(200, 300), b(440, 300);
                     const auto world_point = [&](const Eigen::Vector2d& px) {
                       const Eigen::Vector3d ray =
                           frame.world_from_cam.rotation * seq.intrinsics().PixelToNormalized(px).homogeneous();
                       const auto hit = seq.scene().RayCast(frame.world_from_cam.translation, ray);
                       EXPECT_TRUE(hit.has_value());
                       return Eigen::Vector3d(frame.world_from_cam.translation + (hit ? hit->t : 0.0) * ray);
                     };
                     return ScaleReference{KnownDistanceReference{a, b, (world_point(a) - world_point(b)).norm()}};
                   },
                   "handheld", 30),
               0.03);
}

TEST(TrackingPipeline, ScaleReferenceBeforeAnyMapWaitsForIt) {
  synth::SynthOptions so;
  so.frames = 2;
  auto seq = synth::SyntheticSequence::Create(so);
  ASSERT_TRUE(seq.ok());
  auto pipeline = TrackingPipeline::Create((*seq)->intrinsics(), PipelineOptions());
  ASSERT_TRUE(pipeline.ok());
  const TrackingPipeline::ScaleOutcome height = (*pipeline)->SetScaleReference({CameraHeightReference{1.5}});
  EXPECT_FALSE(height.applied);
  EXPECT_TRUE(height.pending);
  EXPECT_EQ(height.status.code(), absl::StatusCode::kFailedPrecondition);
  const TrackingPipeline::ScaleOutcome known =
      (*pipeline)->SetScaleReference({KnownDistanceReference{{10, 10}, {100, 100}, 1.0}});
  EXPECT_FALSE(known.applied);
  EXPECT_FALSE(known.pending);  // judged in the frame it was marked in, or not at all
  const TrackingPipeline::ScaleOutcome bad = (*pipeline)->SetScaleReference({CameraHeightReference{0.0}});
  EXPECT_EQ(bad.status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status.message().find("camera_height.height_m"), absl::string_view::npos);
}

}  // namespace
}  // namespace marrt

namespace marrt {
namespace {

// Loss and relocalisation: the lens is covered for five frames while the camera keeps moving;
// when the scene is back, the tracker relocalises against its keyframes (ORB + PnP) in the same
// world frame instead of starting a new map, and the whole trajectory still matches the truth
// under one similarity.
TEST(TrackingPipeline, RelocalisesAfterTheLensWasCovered) {
  synth::SynthOptions so;
  so.scenario = "orbit";
  so.frames = 60;
  auto seq = synth::SyntheticSequence::Create(so);
  ASSERT_TRUE(seq.ok()) << seq.status();
  auto pipeline = TrackingPipeline::Create((*seq)->intrinsics(), PipelineOptions());
  ASSERT_TRUE(pipeline.ok()) << pipeline.status();
  const Trajectory truth = (*seq)->GroundTruth();
  Trajectory estimate, matched_truth;
  int relocalised_at = -1, lost = 0, new_maps = 0;
  for (int i = 0; i < so.frames; ++i) {
    cv::Mat gray;
    if (i >= 30 && i < 35) {
      gray = cv::Mat(so.height, so.width, CV_8UC1, cv::Scalar(3));  // covered
    } else {
      auto frame = (*seq)->Render(i);
      ASSERT_TRUE(frame.ok());
      cv::cvtColor(frame->image, gray, cv::COLOR_BGR2GRAY);
    }
    const FrameReport report = (*pipeline)->Process(gray, i / 30.0);
    lost += report.state == TrackingState::kLost;
    new_maps += report.state == TrackingState::kNewMap;
    if (report.state == TrackingState::kRelocalized && relocalised_at < 0) relocalised_at = i;
    if (i >= 30 && i < 35) {
      EXPECT_FALSE(report.has_pose) << "a pose from a covered lens at frame " << i;
    }
    if (report.has_pose) {
      estimate.push_back({i / 30.0, report.world_from_cam});
      matched_truth.push_back({i / 30.0, truth[i].world_from_cam});
    }
  }
  EXPECT_GE(lost, 5);
  EXPECT_EQ(new_maps, 0);
  ASSERT_GE(relocalised_at, 35);
  EXPECT_LE(relocalised_at, 37);
  auto report = eval::EvaluateTrajectory(matched_truth, estimate);
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_LE(report->ate_sim3_percent_of_path, 1.0) << eval::ToJson(*report);
  std::printf("relocalised at frame %d; ATE over the whole run %.3f %% of the path\n", relocalised_at,
              report->ate_sim3_percent_of_path);
}

// A session that runs for half a minute over the same ground: the orbit played forth and back
// (as marrt-load plays its clip), 930 frames, grey as decoded from JPEG at quality 90. Local
// bundle adjustment moves the newest keyframes while tracking goes on from them; unless what
// tracking made since moves with them, the next PnP finds the adjusted and the newer points
// disagreeing, drops good tracks, and the map decays: before the fix this run made 105 keyframes
// and ended at ATE 0.78 % of the path (served over gRPC, the same clip lost track at frame 868);
// with it, 75 keyframes and 0.014 %.
TEST(TrackingPipeline, ALongBackAndForthSessionKeepsItsMap) {
  synth::SynthOptions so;
  so.scenario = "orbit";
  so.frames = 120;
  auto seq = synth::SyntheticSequence::Create(so);
  ASSERT_TRUE(seq.ok()) << seq.status();
  std::vector<cv::Mat> clip;
  for (int i = 0; i < so.frames; ++i) {
    auto frame = (*seq)->Render(i);
    ASSERT_TRUE(frame.ok()) << frame.status();
    std::vector<uchar> jpeg;
    cv::imencode(".jpg", frame->image, jpeg, {cv::IMWRITE_JPEG_QUALITY, 90});
    clip.push_back(cv::imdecode(jpeg, cv::IMREAD_GRAYSCALE));
  }
  const Trajectory truth = (*seq)->GroundTruth();
  auto pipeline = TrackingPipeline::Create((*seq)->intrinsics(), PipelineOptions());
  ASSERT_TRUE(pipeline.ok()) << pipeline.status();
  Trajectory estimate, matched_truth;
  int lost = 0, keyframes = 0;
  constexpr int kFrames = 930;
  for (int k = 0, i = 0, step = 1; k < kFrames; ++k) {
    const FrameReport report = (*pipeline)->Process(clip[i], k / 30.0);
    lost += !report.has_pose && k > 10;
    keyframes += report.keyframe;
    if (report.has_pose) {
      estimate.push_back({k / 30.0, report.world_from_cam});
      matched_truth.push_back({k / 30.0, truth[i].world_from_cam});
    }
    if (i + step < 0 || i + step >= so.frames) step = -step;
    i += step;
  }
  auto report = eval::EvaluateTrajectory(matched_truth, estimate);
  ASSERT_TRUE(report.ok()) << report.status();
  std::printf("%d frames forth and back: %d without a pose, %d keyframes, ATE %.3f %% of the path\n", kFrames, lost,
              keyframes, report->ate_sim3_percent_of_path);
  EXPECT_EQ(lost, 0);
  EXPECT_LE(keyframes, kFrames / 8);
  EXPECT_LE(report->ate_sim3_percent_of_path, 0.2) << eval::ToJson(*report);
}

}  // namespace
}  // namespace marrt
