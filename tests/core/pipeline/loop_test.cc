// Loop closure in the pipeline on the rendered loop (tools/synth/scenario.h: a walk once round
// the room and on, facing the walls): the last part of the walk sees the first views again
// after everything of them left the image, by then through a map that has drifted. With loop
// closure (map/loop_closer.h) the place is recognised, the map, the poses reported and the
// anchors move back, and the global bundle adjustment after it runs; without, the drift stays.
// Measured on the same frames both ways: the trajectory's error, the drift on return (the
// revisiting frames' error once the start of the walk is aligned with the truth) and the error
// of an anchor placed early, as the camera sees it again. The sequence is rendered once. Both
// runs follow their tracks with KLT alone, the default: anchored tracks (track/anchored_refiner.h)
// drift less here before the loop closes (drift on return 0.075 m against 0.097 m) and the
// closure then takes out less (to 0.036 m, docs/tracking.md); what is tested here is that closing
// the loop takes out the drift there is.
#include <cstdio>
#include <optional>
#include <vector>

#include <gtest/gtest.h>

#include "server/core/pipeline/tracking_pipeline.h"
#include "server/core/register/virtual_scene.h"
#include "tests/core/preprocess/rendered_frames.h"
#include "tools/eval/alignment.h"
#include "tools/eval/trajectory_metrics.h"
#include "tools/synth/synthetic_sequence.h"

namespace marrt {
namespace {

constexpr int kFrames = 300;  // 1.2 turns: frames 250.. see frames 0.. again
constexpr int kFramesPerTurn = 250;
constexpr int kAnchorFrame = 35;  // the anchor is placed here, and seen again 250 frames on

struct RenderedLoopSequence {
  CameraIntrinsics intrinsics;
  std::vector<cv::Mat> gray;
  Trajectory ground_truth;
  synth::Scene geometry;
};

const RenderedLoopSequence& RenderedLoop() {
  static const RenderedLoopSequence* loop = [] {
    auto* l = new RenderedLoopSequence;
    const preprocess_test::RenderRequest request{
        .scenario = "loop", .frames = kFrames, .width = 320, .height = 240, .noise_sigma = 2.0};
    synth::SynthOptions so;  // the same sequence: its camera, path and room
    so.scenario = request.scenario;
    so.frames = request.frames;
    so.width = request.width;
    so.height = request.height;
    auto seq = synth::SyntheticSequence::Create(so);
    EXPECT_TRUE(seq.ok()) << seq.status();
    if (!seq.ok()) return l;
    l->intrinsics = (*seq)->intrinsics();
    l->ground_truth = (*seq)->GroundTruth();
    l->geometry = (*seq)->scene();
    l->gray = preprocess_test::RenderGray(request, 0, kFrames);
    return l;
  }();
  return *loop;
}

struct LoopRun {
  std::vector<std::optional<Rigid3d>> newest, live;       // world_from_cam per frame
  std::vector<std::vector<WorldCorrection>> world_moved;  // per frame
  int closed_at = -1;
  double ate_percent = 0.0;
};

LoopRun RunLoop(const PipelineOptions& options) {
  const RenderedLoopSequence& loop = RenderedLoop();
  LoopRun run;
  run.newest.resize(loop.gray.size());
  run.live.resize(loop.gray.size());
  run.world_moved.resize(loop.gray.size());
  auto pipeline = TrackingPipeline::Create(loop.intrinsics, options);
  EXPECT_TRUE(pipeline.ok()) << pipeline.status();
  if (!pipeline.ok()) return run;
  for (size_t i = 0; i < loop.gray.size(); ++i) {
    FrameReport report = (*pipeline)->Process(loop.gray[i], loop.ground_truth[i].timestamp_s);
    if (report.loop_closed && run.closed_at < 0) run.closed_at = static_cast<int>(i);
    for (const RevisedPose& revised : report.revised_poses) run.newest[revised.sequence] = revised.world_from_cam;
    if (report.has_pose) run.newest[i] = run.live[i] = report.world_from_cam;
    run.world_moved[i] = std::move(report.world_moved);
  }
  Trajectory estimate, truth;
  for (size_t i = 0; i < run.newest.size(); ++i) {
    if (!run.newest[i]) continue;
    estimate.push_back({loop.ground_truth[i].timestamp_s, *run.newest[i]});
    truth.push_back(loop.ground_truth[i]);
  }
  EXPECT_EQ(estimate.size(), loop.gray.size()) << "every frame posed";
  auto report = eval::EvaluateTrajectory(truth, estimate);
  EXPECT_TRUE(report.ok()) << report.status();
  if (report.ok()) run.ate_percent = report->ate_sim3_percent_of_path;
  return run;
}

// The similarity truth_from_map fitted on the camera centres of frames [0, count): the map as
// it was at the start of the walk, before it drifted.
eval::Sim3d AlignStart(const std::vector<std::optional<Rigid3d>>& poses, int count) {
  std::vector<Eigen::Vector3d> map, truth;
  for (int i = 0; i < count; ++i) {
    if (!poses[i]) continue;
    map.push_back(poses[i]->translation);
    truth.push_back(RenderedLoop().ground_truth[i].world_from_cam.translation);
  }
  auto aligned = eval::UmeyamaAlign(map, truth, /*estimate_scale=*/true);
  EXPECT_TRUE(aligned.ok()) << aligned.status();
  return aligned.ok() ? *aligned : eval::Sim3d();
}

struct Figures {
  double return_drift_m = 0.0;  // mean centre error of the revisiting frames, start aligned
  double anchor_px = 0.0;       // mean error of the early anchor as the revisiting frames see it
  int anchor_views = 0;
  double anchor_placed_px = 0.0;  // the same on the frames just after it was placed (the floor)
};

// `from`: the first frame whose anchor view counts (after the loop closed, in both runs).
Figures Measure(const LoopRun& run, int from) {
  const RenderedLoopSequence& loop = RenderedLoop();
  Figures f;
  const eval::Sim3d truth_from_map = AlignStart(run.newest, kAnchorFrame + 10);
  int revisits = 0;
  for (int i = kFramesPerTurn; i < kFrames; ++i) {
    if (!run.newest[i]) continue;
    f.return_drift_m +=
        (truth_from_map * run.newest[i]->translation - loop.ground_truth[i].world_from_cam.translation).norm();
    ++revisits;
  }
  f.return_drift_m /= std::max(1, revisits);

  // The anchor: where the centre ray of the anchor frame meets the wall, placed in the map by the
  // pose the camera had then (its live pose) at the true distance in that map's unit.
  const Rigid3d& truth_cam = loop.ground_truth[kAnchorFrame].world_from_cam;
  const Eigen::Vector3d ray = truth_cam.rotation * Eigen::Vector3d::UnitZ();
  const std::optional<synth::RayHit> hit = loop.geometry.RayCast(truth_cam.translation, ray);
  EXPECT_TRUE(hit.has_value());
  if (!hit || !run.live[kAnchorFrame]) return f;
  const Eigen::Vector3d anchor_true = truth_cam.translation + hit->t * ray;
  // The map's unit then: from the live poses up to the anchor frame (what the camera had).
  const double unit_m = AlignStart(run.live, kAnchorFrame + 10).scale;
  const Eigen::Vector3d anchor_in_cam = Eigen::Vector3d(0.0, 0.0, hit->t / unit_m);
  VirtualScene scene;
  EXPECT_TRUE(scene
                  .SetAnchor("a", Rigid3d(Eigen::Quaterniond::Identity(), *run.live[kAnchorFrame] * anchor_in_cam),
                             kAnchorFrame)
                  .ok());
  const CameraIntrinsics& k = loop.intrinsics;
  auto pixel = [&](const Rigid3d& world_from_cam, const Eigen::Vector3d& x) -> std::optional<Eigen::Vector2d> {
    const Eigen::Vector3d c = world_from_cam.Inverse() * x;
    if (c.z() <= 0.1) return std::nullopt;
    const Eigen::Vector2d p(k.fx * c.x() / c.z() + k.cx, k.fy * c.y() / c.z() + k.cy);
    if (p.x() < 0 || p.y() < 0 || p.x() >= k.width || p.y() >= k.height) return std::nullopt;
    return p;
  };
  int placed_views = 0;
  for (int i = kAnchorFrame + 1; i < kFrames; ++i) {
    if (!run.world_moved[i].empty()) scene.FollowWorld(run.world_moved[i]);  // as ArRegister does
    if (!run.live[i]) continue;
    const std::optional<Eigen::Vector2d> seen = pixel(loop.ground_truth[i].world_from_cam, anchor_true);
    const std::optional<Eigen::Vector2d> drawn = pixel(*run.live[i], scene.WorldFromAnchor("a")->translation);
    if (!seen || !drawn) continue;
    if (i < kFramesPerTurn) {
      f.anchor_placed_px += (*drawn - *seen).norm();
      ++placed_views;
      continue;
    }
    if (i < from) continue;
    f.anchor_px += (*drawn - *seen).norm();
    ++f.anchor_views;
  }
  f.anchor_px /= std::max(1, f.anchor_views);
  f.anchor_placed_px /= std::max(1, placed_views);
  return f;
}

TEST(Loop, ClosingTheLoopTakesTheDriftOutOfTheMapThePosesAndTheAnchors) {
  PipelineOptions with;
  with.anchor.enabled = false;  // a map that drifts (above)
  PipelineOptions without = with;
  without.loop_closer.enabled = false;
  const LoopRun open = RunLoop(without);
  const LoopRun closed = RunLoop(with);
  const int seen_again_from = std::max(closed.closed_at, kFramesPerTurn);  // compared on the same frames
  const Figures before = Measure(open, seen_again_from), after = Measure(closed, seen_again_from);
  std::printf(
      "loop closed at frame %d; ATE %.3f -> %.3f %% of the path; drift on return %.3f -> %.3f m; "
      "the anchor from frame %d seen again %.1f -> %.1f px (%d frames; %.1f / %.1f px just after it was "
      "placed)\n",
      closed.closed_at, open.ate_percent, closed.ate_percent, before.return_drift_m, after.return_drift_m, kAnchorFrame,
      before.anchor_px, after.anchor_px, after.anchor_views, before.anchor_placed_px, after.anchor_placed_px);
  EXPECT_EQ(open.closed_at, -1);
  EXPECT_GE(closed.closed_at, kFramesPerTurn);
  EXPECT_LT(closed.ate_percent, 0.6 * open.ate_percent);
  EXPECT_LT(after.return_drift_m, 0.4 * before.return_drift_m);
  EXPECT_GE(after.anchor_views, 10);
  EXPECT_GT(before.anchor_px, 1.0);
  EXPECT_LT(after.anchor_px, 0.75 * before.anchor_px);
  // Where the anchor was placed it is drawn where it is, in both runs (the measurement's floor).
  EXPECT_LT(before.anchor_placed_px, 0.5);
  EXPECT_LT(after.anchor_placed_px, 0.5);
}

}  // namespace
}  // namespace marrt
