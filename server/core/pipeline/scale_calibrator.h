// Scale Calibrator, SCal (thesis 4.1.4; complexity 5.1: O(w·h) for the board search, O(P) over
// the P map points seen, O(I·P) for the ground plane's RANSAC): upgrades a monocular map from the
// similarity stratum (the first baseline is 1) to the Euclidean one (metres) with one metric
// reference in a tracked frame:
//   - a chessboard of known square size: its pose from PnP (metric) gives the board's plane in
//     the camera; each map point seen inside the board has a metric depth along its ray and a
//     depth in map units, and their ratios agree when the point lies on the board (median, with
//     the spread as the check);
//   - a known distance between two pixels the client marks: each pixel takes its depth from the
//     map points seen around it (inverse depth fitted as an affine function of the image
//     coordinates, exact on a plane), and the distance between the two back-projected points in
//     map units against the metres given;
//   - a known camera height over the ground: the ground is found among the dominant planes of
//     the map points in view (sequential RANSAC on PlaneEstimator) as the lowest of those that
//     face the image's "up" within `max_ground_tilt_deg`, spread in two directions and hold at
//     least half the points of the best of them; the camera centre's distance to it in map units
//     against the metres given. It needs the ground in view (min_ground_points on it).
// It lives with the pipeline, not in camera/, because it reads the map.
#pragma once

#include <string>
#include <variant>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "server/core/camera/point_rectifier.h"
#include "server/core/util/rigid3.h"

namespace marrt {

struct ChessboardScaleReference {
  int columns = 0, rows = 0;  // inner corners
  double square_size_m = 0.0;
};
struct KnownDistanceReference {
  Eigen::Vector2d pixel_a = Eigen::Vector2d::Zero(), pixel_b = Eigen::Vector2d::Zero();
  double distance_m = 0.0;
};
struct CameraHeightReference {
  double height_m = 0.0;
};

struct ScaleReference {
  std::variant<ChessboardScaleReference, KnownDistanceReference, CameraHeightReference> kind;

  // InvalidField naming the field ("chessboard.columns/rows", "known_distance.pixel_a", ...;
  // callers root it where the reference came from) for an image of the given size.
  absl::Status Check(int image_width, int image_height) const;
  std::string Name() const;  // "chessboard", "known distance", "camera height"
  // A board or the ground may come into view later: such references wait for a frame that
  // shows them. A known distance is marked in one frame and judged there.
  bool WaitsForView() const { return !std::holds_alternative<KnownDistanceReference>(kind); }
};

struct ScaleCalibratorOptions {
  // Map points needed on the board / around each marked pixel / on the ground.
  int min_board_points = 5;
  int min_pixel_neighbours = 3;
  int min_ground_points = 25;
  // Relative spread (median absolute deviation / median) allowed among the per-point estimates.
  double max_spread = 0.15;
  // Map points within this radius of a marked pixel give it its depth (the nearest `neighbours`).
  double neighbour_radius_px = 40.0;
  int neighbours = 6;
  // Ground plane: inlier band as a fraction of the median depth of the map points, and the
  // largest angle between its normal and the image's up direction.
  double ground_band = 0.01;
  double max_ground_tilt_deg = 60.0;
  uint64_t seed = 1;

  absl::Status Check() const;
};

// What SCal sees of one tracked frame: the image, its pose in map units, and the map points it
// observes (pixel in the image as captured, and position in the world).
struct ScaleFrame {
  cv::Mat gray;
  const PointRectifier* rectifier = nullptr;
  Rigid3d cam_from_world;
  std::vector<Eigen::Vector2d> pixels;
  std::vector<Eigen::Vector3d> points_world;
};

struct MetricScale {
  double metres_per_unit = 0.0;  // multiply map lengths by it to get metres
  int support = 0;               // map points the estimate rests on
  double spread = 0.0;           // relative spread of the per-point estimates
  std::string description;       // for the response's note
};

// The metric scale from `reference` in `frame`. kFailedPrecondition when the frame does not show
// what the reference needs (no board, too few map points on it, no ground plane), with the reason
// and the reference's field ("chessboard", "known_distance.pixel_a", "camera_height");
// kInvalidArgument for a bad reference.
absl::StatusOr<MetricScale> EstimateMetricScale(const ScaleReference& reference, const ScaleFrame& frame,
                                                const ScaleCalibratorOptions& options = {});

}  // namespace marrt
