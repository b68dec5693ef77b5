// How far from the creator's keyframes a second camera joins a session's map (shared_map.h,
// relocalizer.h: the same relocalisation serves a lost tracker and a cut back to an archived
// map) on rendered orbits with exact ground truth. The creator tracks the first
// frames and snapshots its map; a fresh pipeline that expects a shared map is given the
// snapshot and one frame: a view the creator mapped long before its newest keyframes, or a view
// further along the orbit than the creator went. Its pose is compared with the pose the
// creator itself gave that frame (it tracks on past the snapshot).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <vector>

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "server/core/map/relocalizer.h"
#include "server/core/pipeline/tracking_pipeline.h"
#include "tools/synth/synthetic_sequence.h"

namespace marrt {
namespace {

double AngleDeg(const Rigid3d& a, const Rigid3d& b) {
  return Eigen::AngleAxisd(a.rotation.inverse() * b.rotation).angle() * 180.0 / M_PI;
}

struct Joined {
  int frame = 0;
  bool joined = false;
  double nearest_keyframe_deg = 0.0;  // ground-truth view angle to the nearest snapshot keyframe
  double position_percent = NAN;      // |joiner - creator| as % of the creator's mapped path
  double rotation_deg = NAN;          // joiner vs creator
  std::string note;
};

// The creator maps frames [0, mapped) and tracks on to the last query; one joiner per query.
std::vector<Joined> JoinFrom(int width, int height, int mapped, const std::vector<int>& queries) {
  synth::SynthOptions so;
  so.scenario = "orbit";
  so.seed = 1;
  so.frames = 120;  // the path's length: the orbit turns about 1 deg a frame at this count
  so.width = width;
  so.height = height;
  auto seq = synth::SyntheticSequence::Create(so);
  EXPECT_TRUE(seq.ok()) << seq.status();
  std::vector<Joined> out;
  if (!seq.ok()) return out;
  const int frames = *std::max_element(queries.begin(), queries.end()) + 1;
  std::vector<cv::Mat> gray;
  for (int i = 0; i < frames; ++i) {
    auto f = (*seq)->Render(i);
    EXPECT_TRUE(f.ok()) << f.status();
    if (!f.ok()) return out;
    cv::Mat g;
    cv::cvtColor(f->image, g, cv::COLOR_BGR2GRAY);
    gray.push_back(g);
  }
  auto creator = TrackingPipeline::Create((*seq)->intrinsics(), PipelineOptions());
  EXPECT_TRUE(creator.ok()) << creator.status();
  if (!creator.ok()) return out;
  std::map<int, Rigid3d> creator_pose;
  std::vector<int> keyframes;
  std::shared_ptr<const Map> snapshot;
  int last_keyframes = 0;
  for (int i = 0; i < frames; ++i) {
    const FrameReport r = (*creator)->Process(gray[i], i / 30.0);
    if (r.has_pose) creator_pose[i] = r.world_from_cam;
    if (i < mapped && r.keyframes != last_keyframes) keyframes.push_back(i);
    last_keyframes = r.keyframes;
    if (i == mapped - 1) snapshot = (*creator)->SnapshotMap();
  }
  EXPECT_TRUE(snapshot != nullptr);
  EXPECT_TRUE(creator_pose.count(0) && creator_pose.count(mapped - 1));
  if (!snapshot || !creator_pose.count(0) || !creator_pose.count(mapped - 1)) return out;
  const double path = (creator_pose[mapped - 1].translation - creator_pose[0].translation).norm();
  const size_t kept = snapshot->keyframes().size();
  std::printf("orbit %dx%d: frames 0..%d mapped, %zu keyframes made, the newest %zu in the snapshot (%zu points)\n",
              width, height, mapped - 1, keyframes.size(), kept, snapshot->points_world().size());
  for (int j : queries) {
    Joined o;
    o.frame = j;
    o.nearest_keyframe_deg = 1e9;
    const Rigid3d& truth = (*seq)->GroundTruth()[j].world_from_cam;
    for (size_t k = keyframes.size() - std::min(kept, keyframes.size()); k < keyframes.size(); ++k) {
      o.nearest_keyframe_deg =
          std::min(o.nearest_keyframe_deg, AngleDeg(truth, (*seq)->GroundTruth()[keyframes[k]].world_from_cam));
    }
    auto joiner = TrackingPipeline::Create((*seq)->intrinsics(), PipelineOptions());
    EXPECT_TRUE(joiner.ok());
    if (!joiner.ok()) return out;
    (*joiner)->ExpectSharedMap();
    (*joiner)->JoinSharedMap(*snapshot);
    const FrameReport r = (*joiner)->Process(gray[j], 0.0);
    o.joined = r.state == TrackingState::kRelocalized;
    o.note = r.note;
    if (o.joined && creator_pose.count(j)) {
      o.position_percent = 100.0 * (creator_pose[j].translation - r.world_from_cam.translation).norm() / path;
      o.rotation_deg = AngleDeg(creator_pose[j], r.world_from_cam);
    }
    std::printf(
        "  frame %3d, %5.1f deg from the nearest snapshot keyframe: %s, %.2f %% of the path and %.2f deg from "
        "the creator's pose; %s\n",
        j, o.nearest_keyframe_deg, o.joined ? "joined" : "not joined", o.position_percent, o.rotation_deg,
        o.note.c_str());
    out.push_back(o);
  }
  return out;
}

// Every query joined, within the bounds of the creator's pose.
void ExpectEveryOneJoined(const std::vector<Joined>& joined, double max_position_percent, double max_rotation_deg) {
  for (const Joined& j : joined) {
    EXPECT_TRUE(j.joined) << "frame " << j.frame << ": " << j.note;
    if (!j.joined) continue;
    EXPECT_LE(j.position_percent, max_position_percent) << "frame " << j.frame;
    EXPECT_LE(j.rotation_deg, max_rotation_deg) << "frame " << j.frame;
  }
}

// 320x240: nearly every frame is a keyframe here (55 of 60) and the map keeps the newest 40, so
// frames 0-19 have no keyframe of their own left. Measured: every view of the mapped part
// joins, frame 0 too (12.1 deg from the nearest kept keyframe: 48 inliers of 56), within 0.2-0.8 %
// of the path and 0.1-0.35 deg of the creator's pose. Before, only 50 and 59 did: the
// descriptors were matched against the newest 8 keyframes (the last 8 frames) only, with no
// guided matching (now the newest 4 and 4 spread over the older ones, then every map point
// looked for where the first pose puts it). Beyond the map, 61 (1.3 deg further along) joins,
// 65 (3.8 deg) just above the minimum of 30 inliers (32), 68 (5.7 deg) does not.
TEST(JoinRange, EveryViewOfTheMappedPartJoins) {
  const std::vector<Joined> joined = JoinFrom(320, 240, 60, {0, 10, 20, 30, 40, 61});
  ASSERT_EQ(joined.size(), 6u);
  ExpectEveryOneJoined(joined, /*max_position_percent=*/2.0, /*max_rotation_deg=*/0.5);
}

// 640x480: 4 keyframes over 60 frames. Measured: every view up to frame 68 joins, 10.1 deg
// further along the orbit than the nearest keyframe (45 inliers of 52, 0.54 % of the path and
// 0.09 deg from the creator's pose); 72 (12.8 deg) and beyond do not. Before guided matching and
// the denser corners, 63 (6.9 deg) was the last to join.
TEST(JoinRange, AViewTenDegreesBeyondTheMapJoins) {
  const std::vector<Joined> joined = JoinFrom(640, 480, 60, {20, 65, 68});
  ASSERT_EQ(joined.size(), 3u);
  ExpectEveryOneJoined(joined, /*max_position_percent=*/1.0, /*max_rotation_deg=*/0.3);
  EXPECT_GE(joined.back().nearest_keyframe_deg, 9.0);
}

TEST(JoinRange, KeyframesTriedAreTheNewestAndSomeSpreadOverTheOlder) {
  EXPECT_EQ(KeyframesTried(3, 8), (std::vector<int>{2, 1, 0}));
  EXPECT_EQ(KeyframesTried(40, 8), (std::vector<int>{39, 38, 37, 36, 35, 23, 12, 0}));
  EXPECT_EQ(KeyframesTried(9, 8), (std::vector<int>{8, 7, 6, 5, 4, 3, 1, 0}));
  EXPECT_EQ(KeyframesTried(10, 1), (std::vector<int>{9}));
  EXPECT_EQ(KeyframesTried(10, 2), (std::vector<int>{9, 0}));
}

TEST(JoinRange, GuidedMatchingAndQueryCornerOptionsAreChecked) {
  RelocalizerOptions r;
  EXPECT_TRUE(r.Check().ok());
  r.guided_radius_px = -1.0;
  EXPECT_NE(r.Check().message().find("relocalizer.guided_radius_px"), absl::string_view::npos);
  r = RelocalizerOptions();
  r.guided_max_distance = 300;
  EXPECT_NE(r.Check().message().find("relocalizer.guided_max_distance"), absl::string_view::npos);
  r = RelocalizerOptions();
  r.guided_min_inliers = 3;
  EXPECT_NE(r.Check().message().find("relocalizer.guided_min_inliers"), absl::string_view::npos);
  r = RelocalizerOptions();
  r.guided_radius_px = 0.0;  // off
  EXPECT_TRUE(r.Check().ok());

  PipelineOptions p;
  p.relocalization_features_factor = 0;
  EXPECT_NE(p.Check().message().find("relocalization_features_factor"), absl::string_view::npos);
  p = PipelineOptions();
  p.relocalization_min_distance_px = 0.5;
  EXPECT_NE(p.Check().message().find("relocalization_min_distance_px"), absl::string_view::npos);
}

}  // namespace
}  // namespace marrt
