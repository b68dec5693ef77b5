// Anchor placement against exact geometry: map points on a floor and a wall with outliers, a
// board in front of the floor seen only by the dense depth, and nothing to hit.
#include "server/core/register/anchor_placer.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace marrt {
namespace {

constexpr double kDeg = M_PI / 180.0;

// A camera 3 m in front of the origin (world y = -3), 1.5 m high, looking at the origin; world z up.
Rigid3d WorldFromCam() {
  const Eigen::Vector3d eye(0.0, -3.0, 1.5), target(0.0, 0.0, 0.0);
  const Eigen::Vector3d z = (target - eye).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d r;
  r << x, y, z;
  return Rigid3d(r, eye);
}

CameraIntrinsics Camera() {
  CameraIntrinsics c;
  c.width = 640;
  c.height = 480;
  c.fx = c.fy = 500.0;
  c.cx = 319.5;
  c.cy = 239.5;
  return c;
}

// Floor points in [-2, 2]^2 at z = 0, wall points on y = 2, and uniform outliers.
std::vector<Eigen::Vector3d> MapPoints(uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-2.0, 2.0), h(0.0, 2.0), noise(-0.002, 0.002);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 300; ++i) points.emplace_back(u(rng), u(rng), noise(rng));
  for (int i = 0; i < 150; ++i) points.emplace_back(u(rng), 2.0 + noise(rng), h(rng));
  for (int i = 0; i < 60; ++i) points.emplace_back(u(rng), u(rng), h(rng));
  return points;
}

Eigen::Vector2d RayTo(const Rigid3d& cam_from_world, const Eigen::Vector3d& x_world) {
  const Eigen::Vector3d p = cam_from_world * x_world;
  return p.head<2>() / p.z();
}

TEST(AnchorPlacerTest, PlacesOnTheFloorWithItsNormalAsZ) {
  HitScene scene;
  scene.cam_from_world = WorldFromCam().Inverse();
  scene.points_world = MapPoints(1);
  const Eigen::Vector3d target(0.3, -0.4, 0.0);
  auto hit = PlaceAnchor(RayTo(scene.cam_from_world, target), scene);
  ASSERT_TRUE(hit.ok()) << hit.status();
  EXPECT_EQ(hit->surface, "plane");
  EXPECT_LT((hit->world_from_anchor.translation - target).norm(), 0.01)
      << hit->world_from_anchor.translation.transpose();
  const Eigen::Matrix3d axes = hit->world_from_anchor.RotationMatrix();
  EXPECT_LT(std::acos(std::min(1.0, axes.col(2).dot(Eigen::Vector3d::UnitZ()))), 1.0 * kDeg) << axes;
  // x is the camera's x projected onto the floor: the world's x here.
  EXPECT_LT(std::acos(std::min(1.0, axes.col(0).dot(Eigen::Vector3d::UnitX()))), 1.0 * kDeg) << axes;
  EXPECT_NEAR(axes.determinant(), 1.0, 1e-9);
}

TEST(AnchorPlacerTest, PlacesOnTheWallWhereTheRayMeetsItFirst) {
  HitScene scene;
  scene.cam_from_world = WorldFromCam().Inverse();
  scene.points_world = MapPoints(2);
  const Eigen::Vector3d target(-0.5, 2.0, 1.0);
  auto hit = PlaceAnchor(RayTo(scene.cam_from_world, target), scene);
  ASSERT_TRUE(hit.ok()) << hit.status();
  EXPECT_LT((hit->world_from_anchor.translation - target).norm(), 0.02);
  // The wall's normal faces the camera: -y.
  EXPECT_GT(hit->world_from_anchor.RotationMatrix().col(2).dot(-Eigen::Vector3d::UnitY()), std::cos(2.0 * kDeg));
}

TEST(AnchorPlacerTest, DenseDepthInFrontOfThePlaneWins) {
  // A board facing the camera 2 m along its axis covers the image's centre; the map points see
  // only the floor behind it.
  HitScene scene;
  scene.cam_from_world = WorldFromCam().Inverse();
  scene.points_world = MapPoints(3);
  scene.depth_camera = Camera().Resized(320, 240);
  scene.depth = cv::Mat::zeros(240, 320, CV_32F);
  scene.depth(cv::Rect(100, 60, 120, 120)).setTo(2.0f);
  // The board hides the map points behind it.
  std::vector<Eigen::Vector3d> seen;
  for (const Eigen::Vector3d& x : scene.points_world) {
    const Eigen::Vector3d p = scene.cam_from_world * x;
    const Eigen::Vector2d px = scene.depth_camera.NormalizedToPixel(p.head<2>() / p.z());
    if (!cv::Rect(100, 60, 120, 120).contains(cv::Point(static_cast<int>(px.x()), static_cast<int>(px.y())))) {
      seen.push_back(x);
    }
  }
  scene.points_world = seen;
  auto hit = PlaceAnchor(Eigen::Vector2d(0.0, 0.0), scene);
  ASSERT_TRUE(hit.ok()) << hit.status();
  EXPECT_EQ(hit->surface, "depth");
  EXPECT_NEAR(hit->distance, 2.0, 1e-6);
  // The board's normal is the camera's -z.
  const Eigen::Vector3d normal_cam = scene.cam_from_world.rotation * hit->world_from_anchor.RotationMatrix().col(2);
  EXPECT_GT(normal_cam.dot(-Eigen::Vector3d::UnitZ()), std::cos(1.0 * kDeg)) << normal_cam.transpose();

  // Outside the board the floor plane is hit.
  const Eigen::Vector3d floor_point(0.8, -1.0, 0.0);
  hit = PlaceAnchor(RayTo(scene.cam_from_world, floor_point), scene);
  ASSERT_TRUE(hit.ok()) << hit.status();
  EXPECT_EQ(hit->surface, "plane");
  EXPECT_LT((hit->world_from_anchor.translation - floor_point).norm(), 0.01);
}

TEST(AnchorPlacerTest, MapPointsBesideTheTapOverruleAWrongDenseDepth) {
  // The dense depth says 2.5 m where the floor's map points, all around the tap, say otherwise.
  HitScene scene;
  scene.cam_from_world = WorldFromCam().Inverse();
  scene.points_world = MapPoints(5);
  scene.depth_camera = Camera().Resized(320, 240);
  scene.depth = cv::Mat(240, 320, CV_32F, cv::Scalar(2.5f));
  const Eigen::Vector3d floor_point(0.2, -0.6, 0.0);
  const Eigen::Vector2d ray = RayTo(scene.cam_from_world, floor_point);
  // Map points on the floor right beside the tap.
  for (double dx : {-0.02, 0.02}) {
    for (double dy : {-0.02, 0.02}) scene.points_world.emplace_back(floor_point.x() + dx, floor_point.y() + dy, 0.0);
  }
  auto hit = PlaceAnchor(ray, scene);
  ASSERT_TRUE(hit.ok()) << hit.status();
  EXPECT_LT((hit->world_from_anchor.translation - floor_point).norm(), 0.02) << hit->note;
}

// The floor's depth in the depth camera, and a wall 1.5 m behind everything above row `edge_row`:
// a tap just below the edge, as a matcher sees it, with streaks of the wall's depth leaking into
// the two rows under the edge on every other column.
cv::Mat FloorBelowAnEdge(const HitScene& scene, int edge_row) {
  cv::Mat depth(240, 320, CV_32F);
  const Eigen::Vector3d normal_cam = scene.cam_from_world.rotation * Eigen::Vector3d::UnitZ();
  const double offset = -normal_cam.dot(scene.cam_from_world.translation);  // n·X + offset = 0
  for (int v = 0; v < depth.rows; ++v) {
    for (int u = 0; u < depth.cols; ++u) {
      const Eigen::Vector2d xy = scene.depth_camera.PixelToNormalized({u, v});
      const Eigen::Vector3d ray(xy.x(), xy.y(), 1.0);
      const double z = -offset / normal_cam.dot(ray);  // the floor's depth along this pixel's ray
      const bool wall = v < edge_row || (v < edge_row + 2 && u % 2 == 0);
      depth.at<float>(v, u) = static_cast<float>(wall ? z + 1.5 : z);
    }
  }
  return depth;
}

TEST(AnchorPlacerTest, DepthBesideAnEdgeLeavesTheOtherSidesStreaksOut) {
  // The floor seen at 63° from its normal, a tap three depth rows below a depth edge: the window
  // holds the wall's streaks. No map points, so the dense depth alone decides.
  HitScene scene;
  scene.cam_from_world = WorldFromCam().Inverse();
  scene.depth_camera = Camera().Resized(320, 240);
  const Eigen::Vector3d floor_point(0.1, 0.0, 0.0);
  const Eigen::Vector2d ray = RayTo(scene.cam_from_world, floor_point);
  const Eigen::Vector2d px = scene.depth_camera.ProjectNormalized(ray);
  scene.depth = FloorBelowAnEdge(scene, static_cast<int>(std::lround(px.y())) - 3);
  auto hit = PlaceAnchor(ray, scene);
  ASSERT_TRUE(hit.ok()) << hit.status();
  EXPECT_EQ(hit->surface, "depth");
  const double truth = (scene.cam_from_world * floor_point).norm();
  EXPECT_NEAR(hit->distance, truth, 0.002 * truth) << hit->note;
  EXPECT_LT((hit->world_from_anchor.translation - floor_point).norm(), 0.01);
  // The normal is the floor's, not a plane tilted by the streaks.
  EXPECT_GT(hit->world_from_anchor.RotationMatrix().col(2).dot(Eigen::Vector3d::UnitZ()), std::cos(2.0 * kDeg))
      << hit->world_from_anchor.RotationMatrix();
}

TEST(AnchorPlacerTest, MapPointsCheckTheDenseDepthOnASlantedSurface) {
  // The floor's dense depth is exact; its map points beside the tap lie nearer and farther than
  // the tap (the floor slants away), which is no reason to move it. Then the dense depth is 8 %
  // short everywhere (a pair with a poor baseline), and the same map points scale it back.
  HitScene scene;
  scene.cam_from_world = WorldFromCam().Inverse();
  scene.depth_camera = Camera().Resized(320, 240);
  const Eigen::Vector3d floor_point(-0.2, -0.3, 0.0);
  const Eigen::Vector2d ray = RayTo(scene.cam_from_world, floor_point);
  scene.depth = FloorBelowAnEdge(scene, 0);
  for (double dy : {-0.06, -0.03, 0.03, 0.06})
    scene.points_world.emplace_back(floor_point.x(), floor_point.y() + dy, 0.0);
  const double truth = (scene.cam_from_world * floor_point).norm();
  auto hit = PlaceAnchor(ray, scene);
  ASSERT_TRUE(hit.ok()) << hit.status();
  EXPECT_NEAR(hit->distance, truth, 0.002 * truth) << hit->note;
  EXPECT_EQ(hit->note.find("corrected"), std::string::npos) << hit->note;

  scene.depth *= 0.92;
  hit = PlaceAnchor(ray, scene);
  ASSERT_TRUE(hit.ok()) << hit.status();
  EXPECT_NEAR(hit->distance, truth, 0.002 * truth) << hit->note;
  EXPECT_NE(hit->note.find("corrected by 4 map points"), std::string::npos) << hit->note;
}

TEST(AnchorPlacerTest, SaysWhyWhenNothingIsHit) {
  HitScene scene;
  scene.cam_from_world = WorldFromCam().Inverse();
  auto hit = PlaceAnchor(Eigen::Vector2d(0.0, 0.0), scene);
  ASSERT_FALSE(hit.ok());
  EXPECT_EQ(hit.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(hit.status().message().find("map points in view"), std::string::npos) << hit.status();

  // A ray above the horizon misses the floor and the wall's support.
  scene.points_world = MapPoints(4);
  hit = PlaceAnchor(Eigen::Vector2d(0.0, -0.9), scene);
  EXPECT_FALSE(hit.ok());

  EXPECT_FALSE(PlaceAnchor(Eigen::Vector2d(NAN, 0.0), scene).ok());
  AnchorPlacerOptions options;
  options.depth_window = 4;
  EXPECT_FALSE(options.Check().ok());
}

}  // namespace
}  // namespace marrt
