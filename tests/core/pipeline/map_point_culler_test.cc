// Culling of bad map points (map_point_culler.h): exact points stay; a point moved off its
// observations, one behind a keyframe and one PnP kept rejecting go, each for its reason; the
// keyframes then forget them with their descriptor rows, and the options name a bad field.
#include "server/core/pipeline/map_point_culler.h"

#include <gtest/gtest.h>

namespace marrt {
namespace {

constexpr double kFocal = 500.0;

// Two keyframes one unit apart observing points 1..6 exactly; descriptor row i holds i.
struct World {
  KeyframeMap map{4};
  std::unordered_map<uint64_t, Eigen::Vector3d> points;
};

World MakeWorld() {
  World w;
  for (uint64_t id = 1; id <= 6; ++id) w.points[id] = Eigen::Vector3d(-1.0 + 0.4 * id, 0.2 * (id % 3), 5.0 + id);
  for (double x : {0.0, 1.0}) {
    Keyframe k;
    k.cam_from_world.translation = Eigen::Vector3d(-x, 0, 0);
    k.descriptors = cv::Mat(0, 32, CV_8U);
    for (const auto& [id, p] : w.points) {
      const Eigen::Vector3d c = k.cam_from_world * p;
      k.point_ids.push_back(id);
      k.xy.push_back(c.head<2>() / c.z());
      k.pixels.emplace_back(static_cast<float>(kFocal * c.x() / c.z()), static_cast<float>(kFocal * c.y() / c.z()));
      k.descriptors.push_back(cv::Mat(1, 32, CV_8U, cv::Scalar(static_cast<double>(id))));
    }
    w.map.Add(std::move(k));
  }
  return w;
}

TEST(MapPointCuller, KeepsExactPointsAndCullsEachBadOneForItsReason) {
  World w = MakeWorld();
  const MapPointCullerOptions options;
  EXPECT_TRUE(FindBadPoints(w.map, w.points, {}, kFocal, options).points.empty());

  w.points[2] += Eigen::Vector3d(0.1, 0.0, 0.0);           // ~8 px off in both keyframes
  w.points[4] = Eigen::Vector3d(0.0, 0.0, -3.0);           // behind both
  w.points[5] += Eigen::Vector3d(0.001, 0.0, 0.0);         // 0.05 px: within the bound
  const std::unordered_map<uint64_t, int> rejections = {{6, 2}, {1, 1}};
  const CullDecision bad = FindBadPoints(w.map, w.points, rejections, kFocal, options);
  EXPECT_EQ(bad.points, (std::vector<uint64_t>{2, 4, 6}));
  EXPECT_EQ(bad.reprojection, 1);
  EXPECT_EQ(bad.behind, 1);
  EXPECT_EQ(bad.rejected, 1);

  MapPointCullerOptions off;
  off.enabled = false;
  EXPECT_TRUE(FindBadPoints(w.map, w.points, rejections, kFocal, off).points.empty());
}

TEST(MapPointCuller, KeyframesForgetCulledPointsWithTheirDescriptors) {
  World w = MakeWorld();
  w.map.Forget({2, 4});
  EXPECT_FALSE(w.map.References(2));
  EXPECT_FALSE(w.map.References(4));
  EXPECT_TRUE(w.map.References(3));
  for (const Keyframe& k : w.map.keyframes()) {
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
