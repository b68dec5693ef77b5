// SCal (thesis 4.1.4) on scenes with exact ground truth: a map built at an unknown scale k (map
// lengths = metres / k) gives back metres_per_unit = k from a chessboard of known square size,
// from a known distance between two marked pixels, and from the camera's height over the floor
// (with a table top and a wall in view that must not pass for the ground). Bad references and
// frames that do not show what the reference needs get a clear status naming the field.
#include "server/core/pipeline/scale_calibrator.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <Eigen/Geometry>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "server/core/util/field_error.h"

namespace marrt {
namespace {

constexpr double kMapScale = 0.37;  // metres per map unit: what SCal must find

CameraIntrinsics Intrinsics() {
  CameraIntrinsics k;
  k.width = 640;
  k.height = 480;
  k.fx = k.fy = 500.0;
  k.cx = 320.0;
  k.cy = 240.0;
  return k;
}

// A camera 1.6 m above the floor (world z up, floor z = 0) looking along +y, pitched down 25°.
Rigid3d CamFromWorldMetric() {
  // Camera axes in the world: x right = +x, z forward = (0, cos p, −sin p), y down = z × x.
  const double p = 25.0 * M_PI / 180.0;
  const Eigen::Vector3d x(1, 0, 0), z(0, std::cos(p), -std::sin(p));
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d world_from_cam_r;
  world_from_cam_r << x, y, z;
  return Rigid3d(world_from_cam_r, Eigen::Vector3d(0, 0, 1.6)).Inverse();
}

// Adds the metric world point to the frame as a map point (in map units) if the camera sees it.
void Observe(const Eigen::Vector3d& world_m, const CameraIntrinsics& k, const Rigid3d& cam_from_world_m,
             ScaleFrame* frame) {
  const Eigen::Vector3d cam = cam_from_world_m * world_m;
  if (cam.z() <= 0.1) return;
  const Eigen::Vector2d px = k.NormalizedToPixel(cam.hnormalized());
  if (px.x() < 0 || px.y() < 0 || px.x() >= k.width || px.y() >= k.height) return;
  frame->pixels.push_back(px);
  frame->points_world.push_back(world_m / kMapScale);
}

// The frame in map units: the camera's translation scales with the map.
ScaleFrame MapFrame(const PointRectifier& rectifier, const Rigid3d& cam_from_world_m) {
  ScaleFrame frame;
  frame.rectifier = &rectifier;
  frame.cam_from_world = Rigid3d(cam_from_world_m.rotation, cam_from_world_m.translation / kMapScale);
  return frame;
}

TEST(ScaleCalibrator, CameraHeightFindsTheFloorNotTheTableOrTheWall) {
  const CameraIntrinsics k = Intrinsics();
  const PointRectifier rectifier(k);
  const Rigid3d cam_from_world = CamFromWorldMetric();
  ScaleFrame frame = MapFrame(rectifier, cam_from_world);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 0.003);
  for (int i = 0; i < 150; ++i) {  // floor
    Observe({-3 + 6 * u(rng), 1.5 + 6 * u(rng), noise(rng)}, k, cam_from_world, &frame);
  }
  for (int i = 0; i < 120; ++i) {  // a table top 0.75 m high, denser than the floor
    Observe({-0.6 + 1.2 * u(rng), 3 + 0.8 * u(rng), 0.75 + noise(rng)}, k, cam_from_world, &frame);
  }
  for (int i = 0; i < 150; ++i) {  // the far wall
    Observe({-4 + 8 * u(rng), 8 + noise(rng), 3 * u(rng)}, k, cam_from_world, &frame);
  }
  ASSERT_GT(frame.pixels.size(), 250u);
  ScaleReference reference{CameraHeightReference{1.6}};
  const absl::StatusOr<MetricScale> scale = EstimateMetricScale(reference, frame);
  ASSERT_TRUE(scale.ok()) << scale.status();
  EXPECT_NEAR(scale->metres_per_unit, kMapScale, 0.01 * kMapScale) << scale->description;
  EXPECT_GE(scale->support, 60);
}

TEST(ScaleCalibrator, KnownDistanceBetweenTwoMarkedPixels) {
  const CameraIntrinsics k = Intrinsics();
  const PointRectifier rectifier(k);
  const Rigid3d cam_from_world = CamFromWorldMetric();
  ScaleFrame frame = MapFrame(rectifier, cam_from_world);
  std::mt19937_64 rng(8);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int i = 0; i < 400; ++i) Observe({-3 + 6 * u(rng), 1.5 + 6 * u(rng), 0.0}, k, cam_from_world, &frame);
  // Two floor points 1.2 m apart, marked at their pixels.
  const Eigen::Vector3d a(-0.5, 3.0, 0.0), b(0.7, 3.0, 0.0);
  const Eigen::Vector2d pa = k.NormalizedToPixel((cam_from_world * a).hnormalized());
  const Eigen::Vector2d pb = k.NormalizedToPixel((cam_from_world * b).hnormalized());
  ScaleReference reference{KnownDistanceReference{pa, pb, 1.2}};
  const absl::StatusOr<MetricScale> scale = EstimateMetricScale(reference, frame);
  ASSERT_TRUE(scale.ok()) << scale.status();
  EXPECT_NEAR(scale->metres_per_unit, kMapScale, 0.01 * kMapScale) << scale->description;
}

TEST(ScaleCalibrator, ChessboardOfKnownSquareSize) {
  const CameraIntrinsics k = Intrinsics();
  const PointRectifier rectifier(k);
  // A 9x7-square board (8x6 inner corners) of 60 mm squares, 2 m in front, tilted 20°.
  const int columns = 8, rows = 6;
  const double square = 0.06;
  const Rigid3d cam_from_board(Eigen::Matrix3d(Eigen::AngleAxisd(20.0 * M_PI / 180.0, Eigen::Vector3d::UnitY())),
                               Eigen::Vector3d(-0.24, -0.15, 2.0));
  // Render it: each pixel's ray meets the board plane; the square it lands in gives the colour.
  cv::Mat gray(k.height, k.width, CV_8UC1, cv::Scalar(128));
  const Rigid3d board_from_cam = cam_from_board.Inverse();
  for (int v = 0; v < k.height; ++v) {
    for (int c = 0; c < k.width; ++c) {
      const Eigen::Vector3d ray = board_from_cam.rotation * k.PixelToNormalized({c + 0.5, v + 0.5}).homogeneous();
      const double t = -board_from_cam.translation.z() / ray.z();
      const Eigen::Vector3d x = board_from_cam.translation + t * ray;
      const int i = static_cast<int>(std::floor(x.x() / square)) + 1,
                j = static_cast<int>(std::floor(x.y() / square)) + 1;
      if (i < 0 || j < 0 || i > columns || j > rows) {
        if (i >= -1 && j >= -1 && i <= columns + 1 && j <= rows + 1) gray.at<uchar>(v, c) = 255;  // white margin
        continue;
      }
      gray.at<uchar>(v, c) = (i + j) % 2 == 0 ? 20 : 235;
    }
  }
  cv::GaussianBlur(gray, gray, cv::Size(3, 3), 0.7);
  // The world is the camera here; map points on the board and off it (behind, on a wall).
  ScaleFrame frame = MapFrame(rectifier, Rigid3d());
  frame.gray = gray;
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int n = 0; n < 60; ++n) {
    const Eigen::Vector3d on_board(square * (columns - 1) * u(rng), square * (rows - 1) * u(rng), 0.0);
    Observe(cam_from_board * on_board, k, Rigid3d(), &frame);
  }
  for (int n = 0; n < 60; ++n) Observe({-2 + 4 * u(rng), -1.5 + 3 * u(rng), 6.0}, k, Rigid3d(), &frame);
  ScaleReference reference{ChessboardScaleReference{columns, rows, square}};
  const absl::StatusOr<MetricScale> scale = EstimateMetricScale(reference, frame);
  ASSERT_TRUE(scale.ok()) << scale.status();
  EXPECT_NEAR(scale->metres_per_unit, kMapScale, 0.01 * kMapScale) << scale->description;
  EXPECT_GE(scale->support, 40);

  // The same frame with another board size: not found, and said so.
  ScaleReference other{ChessboardScaleReference{9, 6, square}};
  const absl::StatusOr<MetricScale> missing = EstimateMetricScale(other, frame);
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(ErrorField(missing.status()), "chessboard") << missing.status();
}

TEST(ScaleCalibrator, BadReferencesNameTheirField) {
  const CameraIntrinsics k = Intrinsics();
  const PointRectifier rectifier(k);
  ScaleFrame frame = MapFrame(rectifier, Rigid3d());
  const auto field_of = [&](const ScaleReference& r) {
    const absl::StatusOr<MetricScale> s = EstimateMetricScale(r, frame);
    EXPECT_FALSE(s.ok());
    return s.ok() ? std::string() : ErrorField(s.status());
  };
  EXPECT_EQ(field_of({ChessboardScaleReference{1, 6, 0.05}}), "chessboard.columns/rows");
  EXPECT_EQ(field_of({ChessboardScaleReference{8, 6, std::nan("")}}), "chessboard.square_size_m");
  EXPECT_EQ(field_of({KnownDistanceReference{{-1, 3}, {10, 10}, 1.0}}), "known_distance.pixel_a");
  EXPECT_EQ(field_of({KnownDistanceReference{{1, 3}, {10, 1e9}, 1.0}}), "known_distance.pixel_b");
  EXPECT_EQ(field_of({KnownDistanceReference{{1, 3}, {10, 10}, 0.0}}), "known_distance.distance_m");
  EXPECT_EQ(field_of({CameraHeightReference{-1.0}}), "camera_height.height_m");
  // Valid, but the frame shows nothing to judge it by.
  const absl::StatusOr<MetricScale> empty =
      EstimateMetricScale({KnownDistanceReference{{100, 100}, {300, 300}, 1.0}}, frame);
  ASSERT_FALSE(empty.ok());
  EXPECT_EQ(empty.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(ErrorField(empty.status()), "known_distance.pixel_a") << empty.status();
  EXPECT_NE(empty.status().message().find("map points"), absl::string_view::npos);
}

}  // namespace
}  // namespace marrt
