// The map (thesis 4.4.7; map.h): keyframe ids in order, points kept while a keyframe describes
// them or a track follows them and released otherwise, covisibility by shared points, rescaling,
// rejection counts only for described points, the described copy archives and snapshots keep,
// and point ids that never repeat across Clear() and Adopt().
#include "server/core/map/map.h"

#include <gtest/gtest.h>

namespace marrt {
namespace {

Keyframe WithPoints(std::vector<uint64_t> ids, double x) {
  Keyframe k;
  k.cam_from_world.translation = Eigen::Vector3d(x, 0, 0);
  k.point_ids = std::move(ids);
  return k;
}

// A map with points 1..n at (id, 0, 1).
Map WithPointsUpTo(int n, int max_keyframes = 2) {
  Map map(max_keyframes);
  for (int i = 1; i <= n; ++i) map.AddPoint(Eigen::Vector3d(i, 0, 1));
  return map;
}

TEST(Map, KeepsTheNewestKeyframesAndReleasesPointsNoKeyframeDescribesOrTrackFollows) {
  Map map = WithPointsUpTo(6);
  EXPECT_EQ(map.AddKeyframe(WithPoints({1, 2, 3}, 0), {}), 1u);
  EXPECT_EQ(map.AddKeyframe(WithPoints({3, 4}, 1), {}), 2u);
  EXPECT_TRUE(map.Describes(1));
  // Drops the first keyframe: 1 and 2 are described no more; a track still follows 2.
  EXPECT_EQ(map.AddKeyframe(WithPoints({4, 5}, 2), {2}), 3u);
  EXPECT_FALSE(map.HasPoint(1));
  EXPECT_TRUE(map.HasPoint(2));
  EXPECT_FALSE(map.Describes(2));
  EXPECT_TRUE(map.Describes(3));  // the second keyframe describes it
  ASSERT_EQ(map.keyframes().size(), 2u);
  EXPECT_EQ(map.keyframes().front().id, 2u);
  EXPECT_EQ(map.keyframes().back().id, 3u);
  EXPECT_EQ(map.Covisible(3, 1), (std::vector<uint64_t>{2}));  // they share point 4
  EXPECT_TRUE(map.Covisible(3, 2).empty());
  EXPECT_EQ(map.FindKeyframe(1), nullptr);

  // A released point goes unless described; a described one stays for relocalisation.
  map.ReleasePoint(2);
  map.ReleasePoint(4);
  EXPECT_FALSE(map.HasPoint(2));
  EXPECT_TRUE(map.HasPoint(4));
  // 6 was never described nor tracked past a keyframe: still there until released.
  EXPECT_TRUE(map.HasPoint(6));
  map.ReleasePoint(6);
  EXPECT_FALSE(map.HasPoint(6));
}

TEST(Map, RescaleMultipliesEveryLengthAndMakesTheUnitMetric) {
  Map map = WithPointsUpTo(2);
  map.AddKeyframe(WithPoints({1, 2}, 2.0), {});
  EXPECT_FALSE(map.scale_is_metric());
  map.Rescale(0.5);
  EXPECT_TRUE(map.scale_is_metric());
  EXPECT_DOUBLE_EQ(map.FindKeyframe(1)->cam_from_world.translation.x(), 1.0);
  EXPECT_DOUBLE_EQ(map.Point(2).x(), 1.0);
  EXPECT_DOUBLE_EQ(map.Point(2).z(), 0.5);
}

TEST(Map, TransformKeepsWhatEachKeyframeSees) {
  Map map = WithPointsUpTo(2);
  map.AddKeyframe(WithPoints({1, 2}, 2.0), {});
  const Eigen::Vector3d seen_before = map.FindKeyframe(1)->cam_from_world * map.Point(2);
  const Rigid3d new_from_old(Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix(),
                             Eigen::Vector3d(0.5, -1.0, 2.0));
  const Eigen::Vector3d moved = new_from_old * map.Point(2);
  map.Transform(new_from_old);
  EXPECT_TRUE(map.Point(2).isApprox(moved));
  EXPECT_TRUE((map.FindKeyframe(1)->cam_from_world * map.Point(2)).isApprox(seen_before));
  EXPECT_FALSE(map.scale_is_metric());
}

TEST(Map, CountsRejectionsOnlyOfDescribedPoints) {
  Map map = WithPointsUpTo(3);
  map.AddKeyframe(WithPoints({1}, 0), {});
  map.CountRejection(1);
  map.CountRejection(1);
  map.CountRejection(2);  // no keyframe describes it: nothing to cull later
  EXPECT_EQ(map.rejections().at(1), 2);
  EXPECT_FALSE(map.rejections().count(2));
}

TEST(Map, DescribedKeepsKeyframesAndTheirPointsOnly) {
  Map map = WithPointsUpTo(4);
  map.AddKeyframe(WithPoints({1, 3}, 0), {});
  map.CountKeyframes(2);
  map.Rescale(2.0);
  map.CountRejection(1);
  const Map described = map.Described();
  EXPECT_EQ(described.num_points(), 2);
  EXPECT_TRUE(described.HasPoint(1));
  EXPECT_TRUE(described.HasPoint(3));
  EXPECT_FALSE(described.HasPoint(2));
  EXPECT_EQ(described.keyframes().size(), 1u);
  EXPECT_EQ(described.keyframes_made(), 2);
  EXPECT_TRUE(described.scale_is_metric());
  EXPECT_TRUE(described.rejections().empty());
  EXPECT_TRUE(described.Describes(3));
}

TEST(Map, PointIdsNeverRepeatAcrossClearAndAdopt) {
  Map map = WithPointsUpTo(3);
  map.Clear();
  EXPECT_TRUE(map.empty());
  EXPECT_EQ(map.num_points(), 0);
  EXPECT_FALSE(map.scale_is_metric());
  EXPECT_EQ(map.AddPoint(Eigen::Vector3d::Zero()), 4u);  // numbering goes on

  // Another camera's map numbers its points itself, here up to 10.
  Map other = WithPointsUpTo(10, 5);
  other.AddKeyframe(WithPoints({10}, 0), {});
  map.Adopt(other.Described());
  EXPECT_EQ(map.num_points(), 1);
  EXPECT_EQ(map.keyframes().size(), 1u);
  EXPECT_EQ(map.AddPoint(Eigen::Vector3d::Zero()), 11u);
}

}  // namespace
}  // namespace marrt
