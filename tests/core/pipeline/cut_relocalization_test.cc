// Shot boundaries and archived maps (map_archive.h) on rendered sequences with exact ground
// truth: scene A, a cut to a different scene B (another seed: other layout and textures), and
// a cut back to A further along its path. B starts a new map; A's return relocalises into A's
// archived map within a few frames and is tracked in A's world frame, where it matches the
// ground truth under the similarity fitted on A's first shot alone. And B never relocalises
// into A.
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "server/core/map/map_archive.h"
#include "server/core/pipeline/tracking_pipeline.h"
#include "tools/eval/alignment.h"
#include "tools/synth/synthetic_sequence.h"

namespace marrt {
namespace {

constexpr int kWidth = 640, kHeight = 480;

std::unique_ptr<synth::SyntheticSequence> MakeSequence(const std::string& scenario, uint64_t seed, int frames) {
  synth::SynthOptions so;
  so.scenario = scenario;
  so.seed = seed;
  so.frames = frames;
  so.width = kWidth;
  so.height = kHeight;
  auto seq = synth::SyntheticSequence::Create(so);
  EXPECT_TRUE(seq.ok()) << seq.status();
  return seq.ok() ? std::move(*seq) : nullptr;
}

// A run of consecutive frames of one sequence.
struct Shot {
  synth::SyntheticSequence* sequence;
  int first, count;
};

struct FrameOutcome {
  int shot = 0;
  TrackingState state = TrackingState::kInitializing;
  bool shot_boundary = false;
  bool has_pose = false;
  Rigid3d world_from_cam, truth_world_from_cam;
  std::string note;
  double reloc_archive_ms = 0.0;
};

std::vector<FrameOutcome> RunShots(const std::vector<Shot>& shots, int archive_every_frames = 5) {
  PipelineOptions options;
  options.preprocess.detect_shot_boundaries = true;
  options.map_archive.every_frames = archive_every_frames;
  auto pipeline = TrackingPipeline::Create(shots.front().sequence->intrinsics(), options);
  EXPECT_TRUE(pipeline.ok()) << pipeline.status();
  std::vector<FrameOutcome> out;
  if (!pipeline.ok()) return out;
  for (size_t s = 0; s < shots.size(); ++s) {
    for (int i = shots[s].first; i < shots[s].first + shots[s].count; ++i) {
      auto frame = shots[s].sequence->Render(i);
      EXPECT_TRUE(frame.ok()) << frame.status();
      if (!frame.ok()) return out;
      cv::Mat gray;
      cv::cvtColor(frame->image, gray, cv::COLOR_BGR2GRAY);
      const FrameReport report = (*pipeline)->Process(gray, out.size() / 30.0);
      FrameOutcome o;
      o.shot = static_cast<int>(s);
      o.state = report.state;
      o.shot_boundary = report.shot_boundary;
      o.has_pose = report.has_pose;
      o.world_from_cam = report.world_from_cam;
      o.truth_world_from_cam = frame->world_from_cam;
      o.note = report.note;
      for (const StageTiming& t : report.timings.entries()) {
        if (t.stage == "reloc_archive") o.reloc_archive_ms += t.micros / 1000.0;
      }
      if (report.state != TrackingState::kTracking) {
        std::printf("%3zu shot %zu %-12s%s inliers %3d %s\n", out.size(), s, TrackingStateName(report.state),
                    report.shot_boundary ? " CUT" : "", report.inliers, report.note.c_str());
      }
      // Frames posed anew once a map initialised (the pipeline counts frames from 0 as `out` does).
      for (const RevisedPose& revised : report.revised_poses) {
        FrameOutcome& earlier = out.at(revised.sequence);
        earlier.has_pose = true;
        earlier.world_from_cam = revised.world_from_cam;
      }
      out.push_back(o);
    }
  }
  return out;
}

// A: handheld (swaying 3.5 m from the cluster), B: an orbit around another scene. B's 20
// frames stand in for A's frames 30..49: A comes back where its camera is 20 frames later.
// Measured (640x480): the cut frame 50 itself relocalises into A's map with 89 PnP inliers of
// 96 guided matches (67 of 86 pooled descriptor matches before guided matching); every later
// frame is tracked. Under the similarity fitted on frames 0..29
// (0.64 mm rmse there), frames 50..69 have an rmse of 5.5 mm (0.84 % of A's 0.66 m path; the
// offset is already in the relocalised pose of frame 50 and stays, about 0.16 % of the 3.5 m
// scene depth), hence the bound of 1 %. At 320x240 the same frame gets only 30 inliers of
// 44, right at the minimum; an orbit coming back 4 frames (4 degrees) further along
// relocalises at once, 8 or more frames (9 degrees) further along it does not (the keyframes'
// ORB descriptors stop matching), so the test keeps to what the archive is for: a scene that
// returns to a view its map has seen.
TEST(CutRelocalization, ReturnsToTheFirstMapWhenItsSceneReturns) {
  auto a = MakeSequence("handheld", 1, 70);
  auto b = MakeSequence("orbit", 7, 70);
  ASSERT_TRUE(a && b);
  const std::vector<FrameOutcome> run = RunShots({{a.get(), 0, 30}, {b.get(), 0, 20}, {a.get(), 50, 20}});
  ASSERT_EQ(run.size(), 70u);
  std::vector<int> cuts;
  int new_map_at = -1, back_at = -1;
  for (int i = 0; i < 70; ++i) {
    if (run[i].shot_boundary) cuts.push_back(i);
    if (run[i].shot == 1 && run[i].state == TrackingState::kNewMap && new_map_at < 0) new_map_at = i;
    if (run[i].shot == 1) {
      EXPECT_NE(run[i].state, TrackingState::kRelocalized) << "B relocalised at frame " << i;
    }
    if (run[i].shot == 2 && run[i].state == TrackingState::kRelocalized && back_at < 0) {
      back_at = i;
      EXPECT_NE(run[i].note.find("relocalised into the map before the cut"), std::string::npos) << run[i].note;
    }
  }
  EXPECT_EQ(cuts, (std::vector<int>{30, 50}));
  EXPECT_GT(new_map_at, 30);
  ASSERT_GE(back_at, 50) << "A's return never relocalised into A's map";
  EXPECT_LE(back_at, 52);

  // The similarity that aligns A's first shot with the truth also aligns its return: the same
  // world frame, the same scale.
  std::vector<Eigen::Vector3d> est, truth;
  for (int i = 0; i < 30; ++i) {
    if (!run[i].has_pose) continue;
    est.push_back(run[i].world_from_cam.translation);
    truth.push_back(run[i].truth_world_from_cam.translation);
  }
  ASSERT_GE(est.size(), 15u);
  auto sim3 = eval::UmeyamaAlign(est, truth, /*estimate_scale=*/true);
  ASSERT_TRUE(sim3.ok()) << sim3.status();
  double path = 0.0;
  for (int i = 1; i < 70; ++i) {
    path +=
        (a->GroundTruth()[i].world_from_cam.translation - a->GroundTruth()[i - 1].world_from_cam.translation).norm();
  }
  double first_sq = 0.0;
  for (size_t k = 0; k < est.size(); ++k) first_sq += (*sim3 * est[k] - truth[k]).squaredNorm();
  const double first_rmse_m = std::sqrt(first_sq / est.size());
  double sq = 0.0, worst = 0.0;
  int n = 0;
  for (int i = back_at; i < 70; ++i) {
    EXPECT_TRUE(run[i].has_pose) << "frame " << i << " " << TrackingStateName(run[i].state) << " " << run[i].note;
    EXPECT_NE(run[i].state, TrackingState::kNewMap) << "frame " << i;
    if (!run[i].has_pose) continue;
    const double e = (*sim3 * run[i].world_from_cam.translation - run[i].truth_world_from_cam.translation).norm();
    sq += e * e;
    worst = std::max(worst, e);
    ++n;
  }
  ASSERT_GT(n, 0);
  const double rmse_percent = 100.0 * std::sqrt(sq / n) / path;
  std::printf(
      "back in A's map at frame %d; ATE under the first shot's Sim(3): first shot rmse %.2f mm, after the "
      "return rmse %.2f mm = %.3f %%, max %.2f mm = %.3f %% of the %.3f m path\n",
      back_at, 1e3 * first_rmse_m, 1e3 * std::sqrt(sq / n), rmse_percent, 1e3 * worst, 100.0 * worst / path, path);
  EXPECT_LE(rmse_percent, 1.0);
}

// B's 40 frames, each tried against A's map, never pass the archive's checks (30 PnP inliers at
// an inlier ratio of 0.5, judged on the guided matches once a first pose has 12 inliers), so
// one frame's success is trusted without a confirming second frame. Measured at 640x480: the
// attempt costs 8.3-10.7 ms a frame on average, 13-20 ms at most, over two runs (the frames
// before B's own map exists are described with the denser relocalisation corners); 9.1 /
// 12.6 ms in one run without guided matching and those corners. Before guided matching, B's frames pooled
// up to 45 random descriptor matches and never got a PnP pose.
TEST(CutRelocalization, AnotherSceneNeverRelocalisesIntoTheFirstMap) {
  auto a = MakeSequence("handheld", 1, 70);
  auto b = MakeSequence("orbit", 7, 70);
  ASSERT_TRUE(a && b);
  // Every frame of B tried against A, not only every 5th tracked one.
  const std::vector<FrameOutcome> run = RunShots({{a.get(), 0, 30}, {b.get(), 0, 40}}, /*archive_every_frames=*/1);
  int new_maps = 0, b_poses = 0, tries = 0;
  double total_ms = 0.0, worst_ms = 0.0;
  for (size_t i = 30; i < run.size(); ++i) {
    EXPECT_NE(run[i].state, TrackingState::kRelocalized) << "frame " << i << ": " << run[i].note;
    new_maps += run[i].state == TrackingState::kNewMap;
    b_poses += run[i].has_pose;
    total_ms += run[i].reloc_archive_ms;
    tries += run[i].reloc_archive_ms > 0.0;
    worst_ms = std::max(worst_ms, run[i].reloc_archive_ms);
  }
  EXPECT_EQ(new_maps, 1);
  EXPECT_GE(b_poses, 25);
  EXPECT_EQ(tries, 40);
  std::printf("reloc_archive on B's %d frames: mean %.2f ms, max %.2f ms\n", tries, total_ms / tries, worst_ms);
}

Map MapWithKeyframes(int keyframes) {
  Map map(4);
  for (int k = 0; k < keyframes; ++k) map.AddKeyframe(Keyframe(), {});
  return map;
}

TEST(MapArchive, KeepsTheNewestMapsThatHaveKeyframes) {
  MapArchiveOptions options;
  options.max_maps = 2;
  MapArchive archive(options);
  archive.Add(MapWithKeyframes(0));  // nothing to relocalise into: not kept
  EXPECT_TRUE(archive.empty());
  archive.Add(MapWithKeyframes(1));
  archive.Add(MapWithKeyframes(2));
  archive.Add(MapWithKeyframes(3));
  ASSERT_EQ(archive.maps().size(), 2u);
  EXPECT_EQ(archive.maps()[0].archive_id, 2u);  // the oldest (id 1) dropped
  EXPECT_EQ(archive.maps()[1].archive_id, 3u);
  const Map taken = archive.Take(0);
  EXPECT_EQ(taken.archive_id, 2u);
  EXPECT_EQ(taken.keyframes().size(), 2u);
  ASSERT_EQ(archive.maps().size(), 1u);
  EXPECT_EQ(archive.maps()[0].archive_id, 3u);
}

TEST(MapArchive, OffKeepsNothing) {
  MapArchiveOptions options;
  options.max_maps = 0;
  MapArchive archive(options);
  archive.Add(MapWithKeyframes(2));
  EXPECT_TRUE(archive.empty());
}

TEST(MapArchive, CheckNamesTheBadField) {
  MapArchiveOptions options;
  options.every_frames = 0;
  EXPECT_NE(options.Check().message().find("map_archive.every_frames"), absl::string_view::npos);
  options = MapArchiveOptions();
  options.relocalizer.min_inlier_ratio = 1.5;
  EXPECT_NE(options.Check().message().find("min_inlier_ratio"), absl::string_view::npos);
  EXPECT_TRUE(MapArchiveOptions().Check().ok());
}

}  // namespace
}  // namespace marrt
