// Loop closure on maps with exact ground truth (server/core/map/pose_graph.h, loop_detector.h,
// loop_closure.h, loop_closer.h). A camera walks 1.2 times round a circle facing out at a
// textured cylinder wall; its map drifts as a monocular map does (a rotation, a change of unit
// and a shift that grow with each keyframe), and the points seen on the second pass are new
// points (tracking does not know it has been there). The checks: the pose graph spreads a
// loop's error, the detector finds the right old keyframe and the drift, and closing brings the
// keyframes back to the truth, merges the points seen twice and leaves a consistent map.
#include <cmath>
#include <cstdio>
#include <unordered_map>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "server/core/map/loop_closer.h"
#include "server/core/map/loop_closure.h"
#include "server/core/map/loop_detector.h"
#include "server/core/map/place_index.h"
#include "server/core/map/pose_graph.h"
#include "server/core/util/splitmix64.h"
#include "server/core/util/world_correction.h"

namespace marrt {
namespace {

using ::testing::HasSubstr;

constexpr double kPi = 3.14159265358979323846;
constexpr double kFocal = 500.0, kWidth = 640.0, kHeight = 480.0;

// Camera k of the walk: on a 3.8 m circle, 1.5 m up, facing out, `step_deg` further round each.
Rigid3d TrueCamFromWorld(int k, double step_deg) {
  const double a = k * step_deg * kPi / 180.0;
  const Eigen::Vector3d eye(3.8 * std::cos(a), 3.8 * std::sin(a), 1.5);
  const Eigen::Vector3d z(std::cos(a), std::sin(a), 0.0);  // looking out
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d world_from_cam;
  world_from_cam << x, y, z;
  return Rigid3d(Eigen::Matrix3d(world_from_cam.transpose()), -(world_from_cam.transpose() * eye));
}

// The drift the map has accumulated by keyframe k: drifted_from_true world.
Sim3d Drift(int k) {
  return Sim3d(1.0 + 0.0005 * k, Eigen::Quaterniond(Eigen::AngleAxisd(0.0009 * k, Eigen::Vector3d::UnitZ())),
               Eigen::Vector3d(0.001 * k, -0.0005 * k, 0.0002 * k));
}

struct Walk {
  Map map{400};
  std::vector<Rigid3d> truth;  // cam_from_world per keyframe, oldest first
  std::vector<uint64_t> keyframe_ids;
};

// 1.2 turns in keyframes `step_deg` apart; the wall has `points` textured points (a descriptor
// each, seen with a few bits flipped).
Walk MakeWalk(double step_deg = 8.0, int points = 2500) {
  Walk walk;
  uint64_t rng = 42;
  std::vector<Eigen::Vector3d> wall(points);
  std::vector<cv::Mat> texture(points);
  for (int i = 0; i < points; ++i) {
    const double a = 2.0 * kPi * (NextSplitMix64(&rng) % 100000) / 100000.0;
    const double h = 3.0 * (NextSplitMix64(&rng) % 100000) / 100000.0;
    const double r = 8.0 + 0.5 * ((NextSplitMix64(&rng) % 1000) / 1000.0 - 0.5);  // a rough wall: not a plane
    wall[i] = Eigen::Vector3d(r * std::cos(a), r * std::sin(a), h);
    texture[i] = cv::Mat(1, 32, CV_8U);
    for (int b = 0; b < 32; ++b) texture[i].at<uint8_t>(0, b) = static_cast<uint8_t>(NextSplitMix64(&rng));
  }
  const int keyframes = static_cast<int>(std::round(1.2 * 360.0 / step_deg)) + 1;
  std::vector<uint64_t> id_of(points, 0);  // the map point a wall point is, on this pass
  std::vector<int> pass_of(points, -1);
  for (int k = 0; k < keyframes; ++k) {
    const Rigid3d truth = TrueCamFromWorld(k, step_deg);
    const int pass = k * step_deg >= 360.0 ? 1 : 0;
    Keyframe keyframe;
    keyframe.sequence = static_cast<uint64_t>(10 * k);
    keyframe.cam_from_world = RigidCamFromWorld(Sim3d(truth) * Drift(k).Inverse());
    for (int i = 0; i < points; ++i) {
      const Eigen::Vector3d x = truth * wall[i];
      if (x.z() < 0.5) continue;
      const Eigen::Vector2d xy = x.head<2>() / x.z();
      const double u = kFocal * xy.x() + kWidth / 2, v = kFocal * xy.y() + kHeight / 2;
      if (u < 0 || u >= kWidth || v < 0 || v >= kHeight) continue;
      if (pass_of[i] != pass) {  // first seen on this pass: a new map point, placed with today's drift
        id_of[i] = walk.map.AddPoint(Drift(k) * wall[i]);
        pass_of[i] = pass;
      }
      cv::Mat d = texture[i].clone();
      for (int f = 0; f < 6; ++f) {
        const int bit = static_cast<int>(NextSplitMix64(&rng) % 256);
        d.at<uint8_t>(0, bit / 8) ^= static_cast<uint8_t>(1u << (bit % 8));
      }
      keyframe.point_ids.push_back(id_of[i]);
      keyframe.pixels.emplace_back(static_cast<float>(u), static_cast<float>(v));
      keyframe.xy.push_back(xy);
      keyframe.descriptors.push_back(d);
    }
    walk.truth.push_back(truth);
    walk.keyframe_ids.push_back(walk.map.AddKeyframe(std::move(keyframe), {}));
  }
  return walk;
}

double CentreError(const Rigid3d& estimate, const Rigid3d& truth) {
  return (estimate.Inverse().translation - truth.Inverse().translation).norm();
}

// The keyframes' camera centres after the best similarity onto the truth: RMS error (ATE), m.
double KeyframeAte(const Map& map, const std::vector<Rigid3d>& truth) {
  const int n = static_cast<int>(truth.size());
  Eigen::Matrix3Xd estimate(3, n), actual(3, n);
  for (int k = 0; k < n; ++k) {
    estimate.col(k) = map.keyframes()[k].cam_from_world.Inverse().translation;
    actual.col(k) = truth[k].Inverse().translation;
  }
  const Eigen::Matrix4d t = Eigen::umeyama(estimate, actual, true);
  const Eigen::Matrix3Xd aligned = (t.topLeftCorner<3, 3>() * estimate).colwise() + t.topRightCorner<3, 1>();
  return std::sqrt((aligned - actual).colwise().squaredNorm().mean());
}

PlaceIndex IndexOf(const Map& map) {
  cv::Mat training;
  for (int k = 0; k < 8; ++k) training.push_back(map.keyframes()[k].descriptors);
  PlaceIndex index(PlaceVocabulary::Train(training, PlaceVocabularyOptions()));
  for (const Keyframe& k : map.keyframes()) index.Add(k.id, k.descriptors);
  return index;
}

TEST(PoseGraph, SpreadsALoopsErrorAlongTheChain) {
  // A chain round a circle whose measured steps each turn 0.3 degrees too far and grow 1 %; the
  // loop edge from the last node to the first is exact.
  constexpr int kNodes = 40;
  std::vector<Rigid3d> truth;
  for (int k = 0; k < kNodes; ++k) truth.push_back(TrueCamFromWorld(k, 9.0));
  const Sim3d bias(1.01, Eigen::Quaterniond(Eigen::AngleAxisd(0.3 * kPi / 180.0, Eigen::Vector3d::UnitY())),
                   Eigen::Vector3d::Zero());
  std::vector<PoseGraphEdge> edges;
  std::vector<Sim3d> drifted = {Sim3d(truth[0])};
  for (int k = 1; k < kNodes; ++k) {
    const Sim3d step = bias * (Sim3d(truth[k]) * Sim3d(truth[k - 1]).Inverse());
    edges.push_back({k - 1, k, step, 1.0});
    drifted.push_back(step * drifted.back());
  }
  edges.push_back({kNodes - 1, 0, Sim3d(truth[0]) * Sim3d(truth[kNodes - 1]).Inverse(), 1.0});
  std::vector<bool> fixed(kNodes, false);
  fixed[0] = true;
  const PoseGraphResult result = OptimizePoseGraph(drifted, fixed, edges, PoseGraphOptions());
  ASSERT_TRUE(result.usable);
  double before = 0.0, after = 0.0;
  for (int k = 0; k < kNodes; ++k) {
    before = std::max(before, CentreError(RigidCamFromWorld(drifted[k]), truth[k]));
    after = std::max(after, CentreError(RigidCamFromWorld(result.cam_from_world[k]), truth[k]));
  }
  std::printf("largest camera centre error: %.3f m before, %.3f m after (cost %.4g -> %.4g)\n", before, after,
              result.initial_cost, result.final_cost);
  EXPECT_GT(before, 1.0);
  EXPECT_LT(after, 0.25 * before);
  EXPECT_LT(CentreError(RigidCamFromWorld(result.cam_from_world[0]), truth[0]), 1e-12);  // fixed
}

TEST(LoopDetector, FindsTheOldKeyframeAndTheDrift) {
  const Walk walk = MakeWalk();
  const PlaceIndex index = IndexOf(walk.map);
  const int last = static_cast<int>(walk.truth.size()) - 1;
  std::string why;
  const std::optional<LoopCandidate> loop =
      DetectLoop(walk.map, index, walk.keyframe_ids[last], LoopDetectorOptions(), kFocal, &why);
  ASSERT_TRUE(loop.has_value()) << why;
  // The old keyframe at the same place: 360 degrees back (45 keyframes of 8), give or take one.
  int matched = -1;
  for (int k = 0; k <= last; ++k) matched = walk.keyframe_ids[k] == loop->matched_keyframe ? k : matched;
  std::printf("keyframe %d sees keyframe %d again: %zu point pairs, score %.3f\n", last, matched,
              loop->point_pairs.size(), loop->score);
  EXPECT_NEAR(matched, last - 45, 2);  // the candidate is pooled with its neighbours
  EXPECT_GE(loop->point_pairs.size(), 50u);
  // old_from_current undoes the drift between the two passes, about Drift(matched) · Drift(last)⁻¹
  // (each point carries the drift of the keyframe that first saw it, a few keyframes either way).
  const Sim3d expected = Drift(matched) * Drift(last).Inverse();
  EXPECT_NEAR(loop->old_from_current_world.scale, expected.scale, 3e-3);
  EXPECT_LT(Eigen::AngleAxisd(loop->old_from_current_world.rotation.conjugate() * expected.rotation).angle(), 5e-3);
}

TEST(LoopDetector, RecentAndCovisibleKeyframesAreNoLoop) {
  const Walk walk = MakeWalk();
  const PlaceIndex index = IndexOf(walk.map);
  std::string why;
  // Halfway round, only the keyframes just before look like this place.
  EXPECT_FALSE(DetectLoop(walk.map, index, walk.keyframe_ids[20], LoopDetectorOptions(), kFocal, &why));
  EXPECT_THAT(why, ::testing::AnyOf(HasSubstr("no older place"), HasSubstr("geometric check")));
}

TEST(LoopClosure, BringsTheDriftedKeyframesBackAndMergesThePoints) {
  Walk walk = MakeWalk();
  const PlaceIndex index = IndexOf(walk.map);
  const int last = static_cast<int>(walk.truth.size()) - 1;
  const std::optional<LoopCandidate> loop =
      DetectLoop(walk.map, index, walk.keyframe_ids[last], LoopDetectorOptions(), kFocal, nullptr);
  ASSERT_TRUE(loop.has_value());
  const double before = KeyframeAte(walk.map, walk.truth);
  const int points_before = walk.map.num_points();
  const LoopClosure closure = CloseLoop(&walk.map, *loop, LoopClosureOptions());
  ASSERT_TRUE(closure.usable);
  // The pose graph alone spreads the loop's error evenly along it (this drift grows evenly, but
  // about the world's origin rather than along the path: part of it stays).
  const double after = KeyframeAte(walk.map, walk.truth);
  EXPECT_LT(after, 0.85 * before);
  EXPECT_EQ(walk.map.num_points(), points_before - static_cast<int>(closure.merged.size()));
  EXPECT_GE(closure.merged.size(), 50u);
  // The merged points tie the loop's ends: a global bundle adjustment over the closed map
  // settles on the observations (exact here) and takes the rest of the drift out.
  const std::optional<BundleProblem> all = GlobalBundleWindow(walk.map, LocalBundleAdjusterOptions(), kFocal);
  ASSERT_TRUE(all.has_value());
  EXPECT_EQ(all->keyframe_ids.size(), walk.truth.size());
  const BundleResult adjusted = AdjustBundle(*all, LocalBundleAdjusterOptions());
  ASSERT_TRUE(adjusted.usable);
  ApplyBundle(adjusted, &walk.map);
  const double adjusted_ate = KeyframeAte(walk.map, walk.truth);
  std::printf(
      "keyframe ATE %.4f m drifted, %.4f m closed (%zu points merged, %.1f ms), %.4f m after global BA "
      "(%.2f -> %.2f px)\n",
      before, after, closure.merged.size(), closure.micros / 1000.0, adjusted_ate, adjusted.initial_rms_px,
      adjusted.final_rms_px);
  EXPECT_LT(adjusted.final_rms_px, 0.1);
  EXPECT_LT(adjusted_ate, 0.1 * before);
  // An anchor placed on the wall in front of the first keyframe, in the map as it was then, is
  // seen again a turn later. Before, the drifted pose there shows it off by the drift; after,
  // it follows the correction of the keyframe current when it was placed, and the corrected
  // pose shows it where it is.
  const Eigen::Vector3d anchor_true(8.0, 0.3, 1.2);  // ahead of keyframe 0 (at azimuth 0)
  const Eigen::Vector3d anchor_map = Drift(0) * anchor_true;
  std::vector<WorldCorrection> corrections;
  for (int k = 0; k <= last; ++k) {
    corrections.push_back({walk.map.keyframes()[k].sequence, closure.new_from_old_world.at(walk.keyframe_ids[k])});
  }
  const Eigen::Vector3d anchor_after = CorrectionAt(corrections, /*placed at frame*/ 2) * anchor_map;
  auto pixel = [](const Rigid3d& cam_from_world, const Eigen::Vector3d& x) -> Eigen::Vector2d {
    const Eigen::Vector3d c = cam_from_world * x;
    return kFocal * c.head<2>() / c.z();
  };
  // The newest keyframe that sees it (azimuth 360: 45 keyframes on).
  const int revisit = 45;
  const Eigen::Vector2d seen = pixel(walk.truth[revisit], anchor_true);
  const double error_before =
      (pixel(RigidCamFromWorld(Sim3d(walk.truth[revisit]) * Drift(revisit).Inverse()), anchor_map) - seen).norm();
  const double error_after = (pixel(walk.map.keyframes()[revisit].cam_from_world, anchor_after) - seen).norm();
  std::printf("an anchor placed at the start, seen again: %.1f px off before, %.1f px after\n", error_before,
              error_after);
  EXPECT_GT(error_before, 10.0);
  EXPECT_LT(error_after, 0.2 * error_before);
}

TEST(LoopCloser, LearnsThePlacesThenClosesOnItsThread) {
  LoopCloserOptions options;
  LoopCloser closer(options);
  Walk walk = MakeWalk();
  // Too few keyframes to learn from yet.
  Map young(400);
  for (int k = 0; k < 3; ++k) {
    Keyframe copy = walk.map.keyframes()[k];
    young.AddKeyframe(std::move(copy), {});
  }
  ASSERT_TRUE(closer.Submit({young, kFocal}));
  std::optional<LoopCloserResult> first = closer.Collect();
  ASSERT_TRUE(first.has_value());
  EXPECT_FALSE(first->closure.has_value());
  EXPECT_THAT(first->note, HasSubstr("learning the places"));
  // The whole walk: the vocabulary is learnt, every keyframe indexed, the loop closed.
  ASSERT_TRUE(closer.Submit({walk.map.Described(), kFocal}));
  EXPECT_FALSE(closer.Submit({walk.map.Described(), kFocal}));  // one job at a time
  std::optional<LoopCloserResult> done = closer.Collect();
  ASSERT_TRUE(done.has_value());
  ASSERT_TRUE(done->closure.has_value()) << done->note;
  EXPECT_EQ(done->indexed_keyframes, static_cast<int>(walk.truth.size()));
  EXPECT_EQ(done->closure->loop.query_keyframe, walk.keyframe_ids.back());
  // Right after a closure the same place is not closed again.
  ASSERT_TRUE(closer.Submit({walk.map.Described(), kFocal}));
  done = closer.Collect();
  ASSERT_TRUE(done.has_value());
  EXPECT_FALSE(done->closure.has_value());
  // Reset forgets the places.
  closer.Reset();
  ASSERT_TRUE(closer.Submit({young, kFocal}));
  done = closer.Collect();
  ASSERT_TRUE(done.has_value());
  EXPECT_THAT(done->note, HasSubstr("learning the places"));
}

TEST(LoopCloserOptions, CheckNamesTheBadField) {
  LoopCloserOptions o;
  o.train_keyframes = 1;
  EXPECT_THAT(o.Check().message(), HasSubstr("train_keyframes"));
  o = LoopCloserOptions();
  o.detector.min_inliers = 2;
  EXPECT_THAT(o.Check().message(), HasSubstr("min_inliers"));
  o = LoopCloserOptions();
  o.apply_after_frames = -1;
  EXPECT_THAT(o.Check().message(), HasSubstr("apply_after_frames"));
  o = LoopCloserOptions();
  o.closure.pose_graph.max_iterations = 0;
  EXPECT_THAT(o.Check().message(), HasSubstr("max_iterations"));
  EXPECT_TRUE(LoopCloserOptions().Check().ok());
}

}  // namespace
}  // namespace marrt
