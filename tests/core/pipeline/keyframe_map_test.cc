// The map's keyframes (thesis 4.4.7): ids in order, points kept while a keyframe describes them
// and released when the last one that did is dropped, covisibility by shared points, rescaling.
#include "server/core/pipeline/keyframe_map.h"

#include <gtest/gtest.h>

namespace marrt {
namespace {

Keyframe WithPoints(std::vector<uint64_t> ids, double x) {
  Keyframe k;
  k.cam_from_world.translation = Eigen::Vector3d(x, 0, 0);
  k.point_ids = std::move(ids);
  return k;
}

TEST(KeyframeMap, KeepsTheNewestAndReleasesPointsNoKeyframeDescribes) {
  KeyframeMap map(2);
  EXPECT_TRUE(map.Add(WithPoints({1, 2, 3}, 0)).empty());
  EXPECT_TRUE(map.Add(WithPoints({3, 4}, 1)).empty());
  EXPECT_TRUE(map.References(1));
  const std::vector<uint64_t> released = map.Add(WithPoints({4, 5}, 2));  // drops the first
  EXPECT_EQ(released, (std::vector<uint64_t>{1, 2}));                      // 3 is still described
  EXPECT_FALSE(map.References(1));
  EXPECT_TRUE(map.References(3));
  ASSERT_EQ(map.keyframes().size(), 2u);
  EXPECT_EQ(map.keyframes().front().id, 2u);
  EXPECT_EQ(map.keyframes().back().id, 3u);
  EXPECT_EQ(map.Covisible(3, 1), (std::vector<uint64_t>{2}));  // they share point 4
  EXPECT_TRUE(map.Covisible(3, 2).empty());
  map.Rescale(0.5);
  EXPECT_DOUBLE_EQ(map.Find(3)->cam_from_world.translation.x(), 1.0);
  EXPECT_EQ(map.Find(1), nullptr);
  map.Clear();
  EXPECT_TRUE(map.empty());
  EXPECT_FALSE(map.References(4));
}

}  // namespace
}  // namespace marrt
