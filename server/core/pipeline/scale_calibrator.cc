#include "server/core/pipeline/scale_calibrator.h"
#include "server/core/util/median.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "server/core/camera/board_detector.h"
#include "server/core/understand/dominant_planes.h"
#include "server/core/util/field_error.h"

namespace marrt {
namespace {

absl::Status NotInView(absl::string_view field, absl::string_view message) {
  return FieldError(absl::StatusCode::kFailedPrecondition, field, message);
}

// Median absolute deviation relative to the median.
double RelativeSpread(const std::vector<double>& v, double median) {
  std::vector<double> deviation;
  deviation.reserve(v.size());
  for (double x : v) deviation.push_back(std::abs(x - median));
  return Median(std::move(deviation)) / std::abs(median);
}

absl::Status CheckPixel(const Eigen::Vector2d& p, int width, int height, absl::string_view field) {
  if (!p.allFinite()) return InvalidField(field, "must be finite");
  if (p.x() < 0 || p.y() < 0 || p.x() >= width || p.y() >= height) {
    return InvalidField(field,
                        absl::StrFormat("(%.1f, %.1f) lies outside the %dx%d image", p.x(), p.y(), width, height));
  }
  return absl::OkStatus();
}

absl::StatusOr<MetricScale> FromChessboard(const ChessboardScaleReference& board, const ScaleFrame& frame,
                                           const ScaleCalibratorOptions& options) {
  BoardSpec spec;
  spec.columns = board.columns;
  spec.rows = board.rows;
  spec.square_size_m = board.square_size_m;
  BoardDetection detection;
  std::string reason;
  if (!DetectBoard(frame.gray, spec, &detection, &reason)) return NotInView("chessboard", reason);
  const CameraIntrinsics& intrinsics = frame.rectifier->intrinsics();
  cv::Mat rvec, tvec;
  if (!cv::solvePnP(detection.board_points, detection.corners, cv::Mat(intrinsics.CvK()), intrinsics.CvDistortion(),
                    rvec, tvec, false, cv::SOLVEPNP_IPPE)) {
    return NotInView("chessboard", "the board's pose could not be solved");
  }
  cv::Mat r;
  cv::Rodrigues(rvec, r);
  // The board's plane in the camera, metres: n·X = n·t with n the board's z axis.
  const Eigen::Vector3d n(r.at<double>(0, 2), r.at<double>(1, 2), r.at<double>(2, 2));
  const Eigen::Vector3d t(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
  const double plane_offset = n.dot(t);
  // The board's outline: its four outer corners (a chessboard's corners are row-major).
  const int c = board.columns, last = board.columns * board.rows - 1;
  const std::vector<cv::Point2f> outline = {detection.corners[0], detection.corners[c - 1], detection.corners[last],
                                            detection.corners[last - (c - 1)]};
  std::vector<double> ratios;
  for (size_t i = 0; i < frame.pixels.size(); ++i) {
    const cv::Point2f px(static_cast<float>(frame.pixels[i].x()), static_cast<float>(frame.pixels[i].y()));
    if (cv::pointPolygonTest(outline, px, false) < 0) continue;
    const double z_map = (frame.cam_from_world * frame.points_world[i]).z();
    const Eigen::Vector3d ray = frame.rectifier->ToNormalized(px).homogeneous();
    const double z_metric = plane_offset / n.dot(ray);  // X = z·ray on the board
    if (!(z_map > 0.0) || !(z_metric > 0.0) || !std::isfinite(z_metric)) continue;
    ratios.push_back(z_metric / z_map);
  }
  if (static_cast<int>(ratios.size()) < options.min_board_points) {
    return NotInView("chessboard", absl::StrCat("the board is in view but only ", ratios.size(),
                                                " map points lie on it, ", options.min_board_points, " needed"));
  }
  MetricScale scale;
  scale.metres_per_unit = Median(ratios);
  scale.support = static_cast<int>(ratios.size());
  scale.spread = RelativeSpread(ratios, scale.metres_per_unit);
  if (scale.spread > options.max_spread) {
    return NotInView("chessboard", absl::StrFormat("the %d map points on the board disagree (spread %.0f%%)",
                                                   scale.support, 100.0 * scale.spread));
  }
  scale.description =
      absl::StrFormat("chessboard %dx%d of %.3f m, %.2f m away: %d map points on it (spread %.1f%%)", board.columns,
                      board.rows, board.square_size_m, t.norm(), scale.support, 100.0 * scale.spread);
  return scale;
}

// The point behind a marked pixel in the camera frame, map units, from the depths of the map
// points seen nearest to it.
struct PixelPoint {
  Eigen::Vector3d point_cam;
  int support = 0;
  double spread = 0.0;
};

absl::StatusOr<PixelPoint> BackProject(const Eigen::Vector2d& pixel, const ScaleFrame& frame,
                                       const ScaleCalibratorOptions& options, absl::string_view field) {
  std::vector<std::pair<double, size_t>> near;  // (squared pixel distance, observation)
  const double r2 = options.neighbour_radius_px * options.neighbour_radius_px;
  for (size_t i = 0; i < frame.pixels.size(); ++i) {
    const double d2 = (frame.pixels[i] - pixel).squaredNorm();
    if (d2 > r2) continue;
    if ((frame.cam_from_world * frame.points_world[i]).z() > 0.0) near.emplace_back(d2, i);
  }
  if (static_cast<int>(near.size()) < options.min_pixel_neighbours) {
    return NotInView(field,
                     absl::StrFormat("only %d map points are seen within %.0f px of (%.1f, %.1f), %d needed: mark "
                                     "points on textured surfaces the map covers",
                                     static_cast<int>(near.size()), options.neighbour_radius_px, pixel.x(), pixel.y(),
                                     options.min_pixel_neighbours));
  }
  std::sort(near.begin(), near.end());
  near.resize(std::min<size_t>(near.size(), options.neighbours));
  // Inverse depth is affine in the normalised image coordinates over a plane: fit 1/z = a·x + b·y
  // + c to the neighbours and read it at the pixel, so a surface seen at a slant (a floor) gives
  // the pixel its own depth, not its neighbours'. Collinear neighbours keep their median depth.
  const cv::Point2f px(static_cast<float>(pixel.x()), static_cast<float>(pixel.y()));
  const Eigen::Vector2d xy = frame.rectifier->ToNormalized(px);
  Eigen::MatrixXd a(near.size(), 3);
  Eigen::VectorXd b(near.size());
  std::vector<double> depths;
  for (size_t k = 0; k < near.size(); ++k) {
    const Eigen::Vector3d x_cam = frame.cam_from_world * frame.points_world[near[k].second];
    const Eigen::Vector2d n = x_cam.hnormalized();
    a.row(static_cast<Eigen::Index>(k)) << n.x(), n.y(), 1.0;
    b(static_cast<Eigen::Index>(k)) = 1.0 / x_cam.z();
    depths.push_back(x_cam.z());
  }
  double depth = Median(depths);
  std::vector<double> residuals;
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const auto& sigma = svd.singularValues();
  if (near.size() >= 3 && sigma(2) > 1e-6 * sigma(0)) {
    const Eigen::Vector3d coefficients = svd.solve(b);
    const double inverse_depth = coefficients.dot(Eigen::Vector3d(xy.x(), xy.y(), 1.0));
    if (inverse_depth > 0.0) depth = 1.0 / inverse_depth;
    for (size_t k = 0; k < near.size(); ++k) {
      const double fit = a.row(static_cast<Eigen::Index>(k)).dot(coefficients);
      residuals.push_back(fit > 0.0 ? std::abs(1.0 / fit - depths[k]) / depths[k] : 1.0);
    }
  } else {
    for (double z : depths) residuals.push_back(std::abs(z - depth) / depth);
  }
  PixelPoint p;
  p.support = static_cast<int>(depths.size());
  p.spread = Median(residuals);
  if (p.spread > options.max_spread) {
    return NotInView(field, absl::StrFormat("the map points around (%.1f, %.1f) disagree on its depth (spread %.0f%%): "
                                            "mark a point inside a surface, not on an edge",
                                            pixel.x(), pixel.y(), 100.0 * p.spread));
  }
  p.point_cam = depth * xy.homogeneous();
  return p;
}

absl::StatusOr<MetricScale> FromKnownDistance(const KnownDistanceReference& known, const ScaleFrame& frame,
                                              const ScaleCalibratorOptions& options) {
  absl::StatusOr<PixelPoint> a = BackProject(known.pixel_a, frame, options, "known_distance.pixel_a");
  if (!a.ok()) return a.status();
  absl::StatusOr<PixelPoint> b = BackProject(known.pixel_b, frame, options, "known_distance.pixel_b");
  if (!b.ok()) return b.status();
  const double units = (a->point_cam - b->point_cam).norm();
  if (!(units > 0.0)) return NotInView("known_distance", "the two pixels back-project to one point");
  MetricScale scale;
  scale.metres_per_unit = known.distance_m / units;
  scale.support = std::min(a->support, b->support);
  scale.spread = std::max(a->spread, b->spread);
  scale.description =
      absl::StrFormat("known distance %.3f m between (%.0f, %.0f) and (%.0f, %.0f): %.4f map units", known.distance_m,
                      known.pixel_a.x(), known.pixel_a.y(), known.pixel_b.x(), known.pixel_b.y(), units);
  return scale;
}

absl::StatusOr<MetricScale> FromCameraHeight(const CameraHeightReference& height, const ScaleFrame& frame,
                                             const ScaleCalibratorOptions& options) {
  // In the camera frame: the camera centre is the origin and the image's up is −y.
  std::vector<Eigen::Vector3d> points;
  std::vector<double> depths;
  for (const Eigen::Vector3d& x : frame.points_world) {
    points.push_back(frame.cam_from_world * x);
    depths.push_back(points.back().norm());
  }
  if (static_cast<int>(points.size()) < options.min_ground_points) {
    return NotInView("camera_height", absl::StrCat("only ", points.size(), " map points in view, ",
                                                   options.min_ground_points, " needed"));
  }
  const double band = options.ground_band * Median(depths);
  const double min_up = std::cos(options.max_ground_tilt_deg * M_PI / 180.0);
  // Sequential RANSAC: the dominant planes one after the other. The ground is the lowest (farthest
  // below the camera) of the planes that face up, spread in two directions (points along one line
  // fit a sheaf of planes) and hold at least half as many points as the best of them: a table
  // top under a floor in view does not hide the floor, and a handful of points low in the image
  // does not pass for it.
  struct Candidate {
    Plane3d plane;
    int support = 0;
  };
  std::vector<Candidate> up_planes;
  DominantPlaneOptions planes;
  planes.inlier_band = band;
  planes.min_points = options.min_ground_points;
  planes.seed = options.seed;
  for (const DominantPlane& found : FindDominantPlanes(points, planes)) {
    Plane3d plane = found.plane;
    if (plane.offset < 0.0) plane = Plane3d{-plane.normal, -plane.offset};  // the camera on the positive side
    const double up = -plane.normal.y();  // the normal points from the plane to the camera
    if (up >= min_up && SpreadsInTwoDirections(points, found.inliers)) {
      up_planes.push_back({plane, static_cast<int>(found.inliers.size())});
    }
  }
  int best_support = 0;
  for (const Candidate& c : up_planes) best_support = std::max(best_support, c.support);
  bool found = false;
  Plane3d ground;
  int ground_support = 0;
  for (const Candidate& c : up_planes) {
    if (2 * c.support < best_support || (found && c.plane.offset <= ground.offset)) continue;
    found = true;
    ground = c.plane;
    ground_support = c.support;
  }
  if (!found) {
    return NotInView("camera_height",
                     absl::StrFormat("no plane of %d or more map points faces up within %.0f deg of the image's up",
                                     options.min_ground_points, options.max_ground_tilt_deg));
  }
  MetricScale scale;
  scale.metres_per_unit = height.height_m / ground.offset;
  scale.support = ground_support;
  scale.description = absl::StrFormat("camera height %.3f m over a plane of %d map points, %.4f map units below",
                                      height.height_m, ground_support, ground.offset);
  return scale;
}

}  // namespace

absl::Status ScaleReference::Check(int image_width, int image_height) const {
  if (const auto* board = std::get_if<ChessboardScaleReference>(&kind)) {
    if (board->columns < 2 || board->rows < 2) {
      return InvalidField("chessboard.columns/rows",
                          absl::StrCat("inner corners must be at least 2x2, got ", board->columns, "x", board->rows));
    }
    if (!(board->square_size_m > 0.0) || !std::isfinite(board->square_size_m)) {
      return InvalidField("chessboard.square_size_m", "must be a positive number of metres");
    }
  } else if (const auto* known = std::get_if<KnownDistanceReference>(&kind)) {
    if (absl::Status s = CheckPixel(known->pixel_a, image_width, image_height, "known_distance.pixel_a"); !s.ok()) {
      return s;
    }
    if (absl::Status s = CheckPixel(known->pixel_b, image_width, image_height, "known_distance.pixel_b"); !s.ok()) {
      return s;
    }
    if ((known->pixel_a - known->pixel_b).norm() < 1.0) {
      return InvalidField("known_distance.pixel_b", "must differ from pixel_a");
    }
    if (!(known->distance_m > 0.0) || !std::isfinite(known->distance_m)) {
      return InvalidField("known_distance.distance_m", "must be a positive number of metres");
    }
  } else if (const auto* height = std::get_if<CameraHeightReference>(&kind)) {
    if (!(height->height_m > 0.0) || !std::isfinite(height->height_m)) {
      return InvalidField("camera_height.height_m", "must be a positive number of metres");
    }
  }
  return absl::OkStatus();
}

std::string ScaleReference::Name() const {
  if (std::holds_alternative<ChessboardScaleReference>(kind)) return "chessboard";
  if (std::holds_alternative<KnownDistanceReference>(kind)) return "known distance";
  return "camera height";
}

absl::Status ScaleCalibratorOptions::Check() const {
  if (min_board_points < 1) return InvalidField("scale.min_board_points", "must be at least 1");
  if (min_pixel_neighbours < 1) return InvalidField("scale.min_pixel_neighbours", "must be at least 1");
  if (min_ground_points < 3) return InvalidField("scale.min_ground_points", "must be at least 3");
  if (!(max_spread > 0.0)) return InvalidField("scale.max_spread", "must be positive");
  if (!(neighbour_radius_px > 0.0)) return InvalidField("scale.neighbour_radius_px", "must be positive");
  if (neighbours < min_pixel_neighbours)
    return InvalidField("scale.neighbours", "must be at least min_pixel_neighbours");
  if (!(ground_band > 0.0)) return InvalidField("scale.ground_band", "must be positive");
  if (!(max_ground_tilt_deg > 0.0 && max_ground_tilt_deg <= 90.0)) {
    return InvalidField("scale.max_ground_tilt_deg", "must lie in (0, 90]");
  }
  return absl::OkStatus();
}

absl::StatusOr<MetricScale> EstimateMetricScale(const ScaleReference& reference, const ScaleFrame& frame,
                                                const ScaleCalibratorOptions& options) {
  if (absl::Status s = options.Check(); !s.ok()) return s;
  if (frame.rectifier == nullptr || frame.pixels.size() != frame.points_world.size()) {
    return InvalidField("scale_frame", "needs a rectifier and one world point per pixel");
  }
  const CameraIntrinsics& intrinsics = frame.rectifier->intrinsics();
  if (absl::Status s = reference.Check(intrinsics.width, intrinsics.height); !s.ok()) return s;
  if (const auto* board = std::get_if<ChessboardScaleReference>(&reference.kind)) {
    if (frame.gray.empty() || frame.gray.type() != CV_8UC1)
      return InvalidField("scale_frame.gray", "must be 8-bit grey");
    return FromChessboard(*board, frame, options);
  }
  if (const auto* known = std::get_if<KnownDistanceReference>(&reference.kind)) {
    return FromKnownDistance(*known, frame, options);
  }
  return FromCameraHeight(std::get<CameraHeightReference>(reference.kind), frame, options);
}

}  // namespace marrt
