// TrackingPipeline on real footage (thesis 5.3, the tracker's accuracy outside the renderer):
// KITTI odometry (a car, ~1.2 m a frame forward), ViSP's rendered Castle (small hand-held-like
// motion) and vtest.avi (a static camera watching people walk), each through its public API only
// (Create, Process), with the OpenCV-only baseline (opencv_vo_baseline.h) on the same frames for
// comparison. Printed per set and tracker: frames with a pose, time to the first pose, ATE
// after Sim(3) alignment (RMSE and % of the ground-truth path), RPE, per-frame time; and our
// state, counts and note per frame where that is short enough to read.
//
// Bounds were set from measured runs with margin (docs/tracking.md); where the tracker does not
// track a set, the test asserts what is true of it (never a wrong pose) rather than a pass.
// Data in ../shared/data (../shared/data/README.md); every test skips when its set is absent.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>

#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include "absl/strings/str_format.h"
#include "server/core/pipeline/pipeline_options.h"
#include "server/core/pipeline/tracking_pipeline.h"
#include "tools/eval/image_sequence.h"
#include "tools/eval/kitti_sequence.h"
#include "tools/eval/opencv_vo_baseline.h"
#include "tools/eval/tracker_adapters.h"
#include "tools/eval/tracker_run.h"
#include "tools/eval/trajectory_metrics.h"
#include "tools/eval/video_sequence.h"
#include "tools/eval/visp_sequence.h"

namespace marrt::eval {
namespace {

namespace fs = std::filesystem;

const std::string kData = std::string(MARRT_SOURCE_DIR) + "/../shared/data";

struct Outcome {
  std::string tracker;
  TrackerRun run;
  TrajectoryReport accuracy;  // when the set has ground truth
  TimeSummary time;
};

// Runs ours or the baseline over `frames` frames; `frame` decodes (not timed).
Outcome RunTrackerOn(bool ours, const CameraIntrinsics& camera, const FrameFunction& frame,
                     const std::function<double(int)>& stamp, int frames, const Trajectory& ground_truth,
                     const PipelineOptions& options = PipelineOptions()) {
  Outcome o;
  o.tracker = ours ? "ours" : "OpenCV VO";
  absl::StatusOr<TrackerRun> run;
  if (ours) {
    auto pipeline = TrackingPipeline::Create(camera, options);
    EXPECT_TRUE(pipeline.ok()) << pipeline.status();
    if (!pipeline.ok()) return o;
    run = RunTracker(TrackWith(pipeline->get()), frame, stamp, frames);
  } else {
    auto baseline = OpenCvVoBaseline::Create(camera, BaselineOptionsLike(options));
    EXPECT_TRUE(baseline.ok()) << baseline.status();
    if (!baseline.ok()) return o;
    run = RunTracker(TrackWith(baseline->get()), frame, stamp, frames);
  }
  EXPECT_TRUE(run.ok()) << run.status();
  if (!run.ok()) return o;
  o.run = *run;
  o.time = Summarize(o.run.frame_ms);
  if (!ground_truth.empty()) {
    auto accuracy = EvaluateTrajectory(ground_truth, o.run.estimate);
    EXPECT_TRUE(accuracy.ok()) << accuracy.status();
    if (accuracy.ok()) o.accuracy = *accuracy;
  }
  return o;
}

Outcome RunSequence(bool ours, const ImageSequence& seq) {
  return RunTrackerOn(
      ours, seq.intrinsics, [&](int i) { return ReadGrayFrame(seq, i); }, [&](int i) { return seq.Timestamp(i); },
      seq.num_frames(), seq.ground_truth);
}

std::string Num(double v, int precision) { return std::isfinite(v) ? absl::StrFormat("%.*f", precision, v) : "-"; }

void PrintTable(const std::string& set, const std::vector<const Outcome*>& outcomes) {
  std::printf(
      "\n%s\n| tracker | frames with pose | first pose (frame, s) | tracked fraction | ATE Sim(3) RMSE | "
      "ATE %% of path | RPE trans / rot deg | median ms | p99 ms |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|\n",
      set.c_str());
  for (const Outcome* o : outcomes) {
    const TrajectoryReport& a = o->accuracy;
    std::printf("| %s | %zu / %d | %s | %.3f | %s | %s | %s / %s | %s | %s |\n", o->tracker.c_str(),
                o->run.estimate.size(), o->run.frames,
                o->run.first_pose_index < 0
                    ? "never"
                    : absl::StrFormat("%d, %.2f", o->run.first_pose_index, o->run.first_pose_time_s).c_str(),
                a.tracked_fraction, Num(a.ate_sim3.rmse, 3).c_str(), Num(a.ate_sim3_percent_of_path, 2).c_str(),
                Num(a.rpe_translation_rmse, 3).c_str(), Num(a.rpe_rotation_rmse_deg, 2).c_str(),
                Num(o->time.median, 1).c_str(), Num(o->time.p99, 1).c_str());
  }
}

// Per posed frame, the angle between its estimated rotation and the true one, both taken
// relative to the first posed frame: scale-free and alignment-free, it shows a wrong pose at
// the frame it happens (NaN without ground truth).
std::vector<double> RelativeRotationErrorsDeg(const Outcome& o, const Trajectory& ground_truth) {
  std::vector<double> err(o.run.frames, std::nan(""));
  int first = -1;
  for (int i = 0; i < o.run.frames && first < 0; ++i) {
    if (o.run.poses[i]) first = i;
  }
  if (ground_truth.empty() || first < 0) return err;
  const Rigid3d& gt_first = ground_truth[first].world_from_cam;
  const Rigid3d& est_first = *o.run.poses[first];
  for (int i = 0; i < o.run.frames; ++i) {
    if (!o.run.poses[i]) continue;
    const Eigen::Quaterniond gt = gt_first.rotation.conjugate() * ground_truth[i].world_from_cam.rotation;
    const Eigen::Quaterniond est = est_first.rotation.conjugate() * o.run.poses[i]->rotation;
    err[i] = RotationAngleDeg(gt, est);
  }
  return err;
}

double MaxFinite(const std::vector<double>& v) {
  double m = 0.0;
  for (double x : v) {
    if (std::isfinite(x)) m = std::max(m, x);
  }
  return m;
}

void PrintFrames(const Outcome& o, const Trajectory& ground_truth) {
  const std::vector<double> rot_err = RelativeRotationErrorsDeg(o, ground_truth);
  std::printf("%s per frame: index state tracked inliers map_points ms rot_err_deg note\n", o.tracker.c_str());
  for (int i = 0; i < o.run.frames; ++i) {
    std::printf("  %3d %-12s %4d %4d %5d %6.1f %7s %s\n", i, o.run.states[i].c_str(), o.run.tracked[i],
                o.run.inliers[i], o.run.map_points[i], o.run.frame_ms[i], Num(rot_err[i], 2).c_str(),
                o.run.notes[i].c_str());
  }
  std::printf("%s: largest rotation error relative to the first posed frame %.2f deg\n", o.tracker.c_str(),
              MaxFinite(rot_err));
}

// States, and notes with their numbers blanked out, with their frame counts: for long runs.
void PrintStateCounts(const Outcome& o) {
  std::map<std::string, int> states, notes;
  for (int i = 0; i < o.run.frames; ++i) {
    ++states[o.run.states[i]];
    std::string note;
    for (char c : o.run.notes[i].substr(0, 110)) {
      const bool digit =
          std::isdigit(static_cast<unsigned char>(c)) || (c == '.' && !note.empty() && note.back() == '#');
      if (!digit) {
        note.push_back(c);
      } else if (note.empty() || note.back() != '#') {
        note.push_back('#');
      }
    }
    ++notes[note];
  }
  std::printf("%s states:", o.tracker.c_str());
  for (const auto& [state, n] : states) std::printf(" %s %d", state.c_str(), n);
  std::printf("\n%s notes:\n", o.tracker.c_str());
  for (const auto& [note, n] : notes) std::printf("  %4d x %s\n", n, note.c_str());
}

// One thread, as marrt-bench tracking times it.
class RealData : public ::testing::Test {
 protected:
  void SetUp() override { cv::setNumThreads(1); }
};

// ---------------------------------------------------------------------------------------------

// KITTI: a car at ~1.2 m a frame on a straight road, 1226x370. Measured (docs/tracking.md):
// ours 51 of 51 frames (frame 0 posed ROTATION_ONLY live, revised in the map at frame 1), ATE
// 0.04 % of the 60 m path (0.10 % without local bundle adjustment), rotation within 1.2 deg of
// the truth relative to the first posed frame; the baseline loses track at frame 29 and
// re-initialises (2.9 %).
TEST_F(RealData, KittiIsTrackedAccurately) {
  const std::string dir = kData + "/kitti_seq1";
  if (!fs::exists(dir)) GTEST_SKIP() << "KITTI sample absent at " << dir << " (see ../shared/data/README.md)";
  auto seq = LoadKittiSequence(dir);
  ASSERT_TRUE(seq.ok()) << seq.status();
  const Outcome ours = RunSequence(true, *seq), cv = RunSequence(false, *seq);
  PrintTable(absl::StrFormat("KITTI kitti_seq1 (%d frames %dx%d, path %.1f m)", seq->num_frames(),
                             seq->intrinsics.width, seq->intrinsics.height, ours.accuracy.path_length),
             {&ours, &cv});
  PrintFrames(ours, seq->ground_truth);
  PrintFrames(cv, seq->ground_truth);

  ASSERT_GE(ours.run.first_pose_index, 0) << "never initialised";
  EXPECT_LE(ours.run.first_pose_index, 3);
  EXPECT_GE(ours.accuracy.tracked_fraction, 0.98) << ToJson(ours.accuracy);
  EXPECT_LE(ours.accuracy.ate_sim3_percent_of_path, 0.08) << ToJson(ours.accuracy);
  EXPECT_LE(MaxFinite(RelativeRotationErrorsDeg(ours, seq->ground_truth)), 4.0);
}

// ViSP Castle-simu: rendered, weakly textured (two boxes and a ramp on a flat grey ground: ~70
// corners), ~1.2 cm and 1.3 deg a frame, 640x480. Measured: ours poses frames 0-2 ROTATION_ONLY,
// has no pose live for frames 3-8 (the initialiser refuses them: parallax < 1 deg, then an
// ambiguous homography), initialises at frame 9 and revises frames 0-8 in the map: 40 of 40
// frames, ATE 0.18 % of the 0.49 m path (0.33 % without local bundle adjustment), rotation
// within 0.9 deg; the baseline
// initialises at frame 5 from a wrong relative pose (translation direction 28 deg off) and
// flips by ~160 deg at frame 11 (ATE 34 %).
TEST_F(RealData, VispCastleIsTrackedOnceInitialised) {
  const std::string dir = kData + "/visp/Castle-simu";
  if (!fs::exists(dir)) GTEST_SKIP() << "ViSP Castle-simu absent at " << dir << " (see ../shared/data/README.md)";
  auto seq = LoadVispSequence(dir);
  ASSERT_TRUE(seq.ok()) << seq.status();
  const Outcome ours = RunSequence(true, *seq), cv = RunSequence(false, *seq);
  PrintTable(absl::StrFormat("ViSP Castle-simu (%d frames %dx%d, path %.3f m)", seq->num_frames(),
                             seq->intrinsics.width, seq->intrinsics.height, ours.accuracy.path_length),
             {&ours, &cv});
  PrintFrames(ours, seq->ground_truth);
  PrintFrames(cv, seq->ground_truth);

  ASSERT_GE(ours.run.first_pose_index, 0) << "never initialised";
  EXPECT_LE(ours.run.first_pose_index, 14);
  // Once initialised, no frame is lost.
  EXPECT_EQ(static_cast<int>(ours.run.estimate.size()), ours.run.frames - ours.run.first_pose_index);
  EXPECT_GE(ours.accuracy.tracked_fraction, 0.95) << ToJson(ours.accuracy);
  EXPECT_LE(ours.accuracy.ate_sim3_percent_of_path, 0.3) << ToJson(ours.accuracy);
  EXPECT_LE(MaxFinite(RelativeRotationErrorsDeg(ours, seq->ground_truth)), 3.0);
}

// vtest.avi: the camera does not move; people walk through the view. A map would claim a
// baseline that does not exist: no frame may leave ROTATION_ONLY, and the orientations reported
// (the camera's own, with the position held) may not drift.
// How far reported poses spread from the first one, in the map's own unit and in degrees.
struct Spread {
  double max_translation = 0.0, max_rotation_deg = 0.0;
};
Spread PoseSpread(const Trajectory& poses) {
  Spread s;
  for (const StampedPose& p : poses) {
    const Rigid3d& first = poses.front().world_from_cam;
    s.max_translation = std::max(s.max_translation, (p.world_from_cam.translation - first.translation).norm());
    s.max_rotation_deg = std::max(s.max_rotation_deg, RotationAngleDeg(p.world_from_cam.rotation, first.rotation));
  }
  return s;
}

// Runs ours and, when `with_baseline`, the OpenCV baseline over the whole video.
std::vector<Outcome> RunVideo(const std::string& path, const PipelineOptions& options, const std::string& suffix,
                              bool with_baseline) {
  std::vector<Outcome> outcomes;
  for (bool ours : {true, false}) {
    if (!ours && !with_baseline) continue;
    auto video = VideoSequence::Open(path);
    EXPECT_TRUE(video.ok()) << video.status();
    if (!video.ok()) return outcomes;
    VideoSequence* v = video->get();
    const double fps = v->fps();
    outcomes.push_back(RunTrackerOn(
        ours, v->intrinsics(), [v](int) { return v->Next(); }, [fps](int i) { return i / fps; }, v->num_frames(), {},
        options));
    outcomes.back().tracker += suffix;
  }
  std::vector<const Outcome*> rows;
  for (const Outcome& o : outcomes) rows.push_back(&o);
  PrintTable("vtest.avi (768x576, static camera, walking people; no ground truth)", rows);
  for (const Outcome& o : outcomes) {
    PrintStateCounts(o);
    if (!o.run.estimate.empty()) {
      const Spread spread = PoseSpread(o.run.estimate);
      std::printf("%s: %zu poses, spread %.3f map units, %.2f deg\n", o.tracker.c_str(), o.run.estimate.size(),
                  spread.max_translation, spread.max_rotation_deg);
    }
  }
  return outcomes;
}

// Measured: neither tracker initialises (the median feature displacement from the reference
// frame stays below DiEst's gate: the people are a minority of the features); ours reports all
// 795 frames ROTATION_ONLY, spread 0 units and 0.01 deg from the first.
TEST_F(RealData, StaticCameraNeverInitialisesFromWalkingPeople) {
  const std::string path = kData + "/video/vtest.avi";
  if (!fs::exists(path)) GTEST_SKIP() << "vtest.avi absent at " << path << " (see ../shared/data/README.md)";
  const std::vector<Outcome> o = RunVideo(path, PipelineOptions(), "", /*with_baseline=*/true);
  ASSERT_EQ(o.size(), 2u);
  EXPECT_EQ(o[0].run.frames, 795);
  for (int i = 0; i < o[0].run.frames; ++i) {
    ASSERT_TRUE(o[0].run.states[i] == "ROTATION_ONLY" || o[0].run.states[i] == "INITIALIZING")
        << "frame " << i << ": " << o[0].run.states[i] << " from a static camera (" << o[0].run.notes[i] << ")";
  }
  EXPECT_GE(o[0].run.estimate.size(), 780u) << "the orientation of a camera that does not move is known";
  const Spread spread = PoseSpread(o[0].run.estimate);
  EXPECT_EQ(spread.max_translation, 0.0);
  EXPECT_LE(spread.max_rotation_deg, 0.2);
  EXPECT_EQ(o[1].run.estimate.size(), 0u) << "the OpenCV baseline initialised from a static camera";
}

// With both parallax gates off (DiEst at 0 px, no rotation-only model) every frame goes to the
// two-view geometry. Measured: the initialiser still refuses every frame (median parallax of the
// triangulated points < 1 deg: the static background dominates). Ours only, to stay well under a
// minute on a loaded machine (an attempt on every frame costs ~13 ms).
TEST_F(RealData, StaticCameraWithoutTheParallaxGateStillNeverInitialises) {
  const std::string path = kData + "/video/vtest.avi";
  if (!fs::exists(path)) GTEST_SKIP() << "vtest.avi absent at " << path << " (see ../shared/data/README.md)";
  PipelineOptions no_gate;
  no_gate.min_init_parallax_px = 0.0;
  no_gate.rotation_only_poses = false;
  const std::vector<Outcome> o = RunVideo(path, no_gate, ", no parallax gate", /*with_baseline=*/false);
  ASSERT_EQ(o.size(), 1u);
  EXPECT_EQ(o[0].run.frames, 795);
  EXPECT_EQ(o[0].run.estimate.size(), 0u) << "a pose from a static camera";
}

}  // namespace
}  // namespace marrt::eval
