// Culling of bad map points (map_point_culler.h): exact points stay; a point moved off its
// observations, one behind a keyframe and one PnP kept rejecting go, each for its reason; they
// leave the map and its keyframes with their descriptor rows; the options name a bad field.
#include "server/core/map/map_point_culler.h"

#include <gtest/gtest.h>

namespace marrt {
namespace {

constexpr double kFocal = 500.0;

// Two keyframes one unit apart observing points 1..6 exactly (ids in order); descriptor row i
// holds i. `moved` replaces some points' positions before the keyframes see the true ones.
Map MakeMap(const std::unordered_map<uint64_t, Eigen::Vector3d>& moved = {}) {
  std::vector<Eigen::Vector3d> truth;
  for (uint64_t id = 1; id <= 6; ++id) truth.emplace_back(-1.0 + 0.4 * id, 0.2 * (id % 3), 5.0 + id);
  Map map(4);
  for (uint64_t id = 1; id <= 6; ++id) {
    const auto m = moved.find(id);
    EXPECT_EQ(map.AddPoint(m != moved.end() ? m->second : truth[id - 1]), id);
  }
  for (double x : {0.0, 1.0}) {
    Keyframe k;
    k.cam_from_world.translation = Eigen::Vector3d(-x, 0, 0);
    k.descriptors = cv::Mat(0, 32, CV_8U);
    for (uint64_t id = 1; id <= 6; ++id) {
      const Eigen::Vector3d c = k.cam_from_world * truth[id - 1];
      k.point_ids.push_back(id);
      k.xy.push_back(c.head<2>() / c.z());
      k.pixels.emplace_back(static_cast<float>(kFocal * c.x() / c.z()), static_cast<float>(kFocal * c.y() / c.z()));
      k.descriptors.push_back(cv::Mat(1, 32, CV_8U, cv::Scalar(static_cast<double>(id))));
    }
    map.AddKeyframe(std::move(k), {});
  }
  return map;
}

TEST(MapPointCuller, KeepsExactPointsAndCullsEachBadOneForItsReason) {
  const MapPointCullerOptions options;
  EXPECT_TRUE(FindBadPoints(MakeMap(), kFocal, options).points.empty());

  std::unordered_map<uint64_t, Eigen::Vector3d> moved;
  moved[2] = Eigen::Vector3d(-1.0 + 0.8 + 0.1, 0.4, 7.0);     // ~8 px off in both keyframes
  moved[4] = Eigen::Vector3d(0.0, 0.0, -3.0);                 // behind both
  moved[5] = Eigen::Vector3d(-1.0 + 2.0 + 0.001, 0.4, 10.0);  // 0.05 px: within the bound
  Map map = MakeMap(moved);
  map.CountRejection(6);
  map.CountRejection(6);
  map.CountRejection(1);
  const CullDecision bad = FindBadPoints(map, kFocal, options);
  EXPECT_EQ(bad.points, (std::vector<uint64_t>{2, 4, 6}));
  EXPECT_EQ(bad.reprojection, 1);
  EXPECT_EQ(bad.behind, 1);
  EXPECT_EQ(bad.rejected, 1);

  MapPointCullerOptions off;
  off.enabled = false;
  EXPECT_TRUE(FindBadPoints(map, kFocal, off).points.empty());

  // Culling removes them from the map; the good ones stay.
  EXPECT_EQ(CullBadPoints(kFocal, options, &map).points, bad.points);
  EXPECT_EQ(map.num_points(), 3);
  EXPECT_FALSE(map.HasPoint(2));
  EXPECT_TRUE(map.HasPoint(5));
  EXPECT_TRUE(map.rejections().count(1));
  EXPECT_FALSE(map.rejections().count(6));
}

TEST(MapPointCuller, KeyframesForgetRemovedPointsWithTheirDescriptors) {
  Map map = MakeMap();
  map.RemovePoints({2, 4});
  EXPECT_FALSE(map.Describes(2));
  EXPECT_FALSE(map.Describes(4));
  EXPECT_TRUE(map.Describes(3));
  EXPECT_FALSE(map.HasPoint(2));
  for (const Keyframe& k : map.keyframes()) {
    ASSERT_EQ(k.point_ids.size(), 4u);
    ASSERT_EQ(k.descriptors.rows, 4);
    ASSERT_EQ(k.xy.size(), 4u);
    ASSERT_EQ(k.pixels.size(), 4u);
    for (size_t i = 0; i < k.point_ids.size(); ++i) {
      EXPECT_NE(k.point_ids[i], 2u);
      EXPECT_EQ(k.descriptors.at<unsigned char>(static_cast<int>(i), 0), k.point_ids[i]) << "rows follow their points";
    }
  }
}

TEST(MapPointCuller, CheckNamesTheBadField) {
  MapPointCullerOptions o;
  o.max_reprojection_px = 0.0;
  EXPECT_NE(std::string(o.Check().message()).find("culling.max_reprojection_px"), std::string::npos);
  o = MapPointCullerOptions();
  o.max_rejections = 0;
  EXPECT_NE(std::string(o.Check().message()).find("culling.max_rejections"), std::string::npos);
}

}  // namespace
}  // namespace marrt
