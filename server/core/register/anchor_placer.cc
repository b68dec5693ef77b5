#include "server/core/register/anchor_placer.h"
#include "server/core/util/median.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include <Eigen/Eigenvalues>

#include "absl/strings/str_format.h"
#include "server/core/understand/dominant_planes.h"
#include "server/core/util/field_error.h"

namespace marrt {
namespace {

// A frame whose z is `normal` and whose x is the camera's x axis projected onto the surface.
Eigen::Matrix3d SurfaceAxes(Eigen::Vector3d normal_cam) {
  if (normal_cam.z() > 0.0) normal_cam = -normal_cam;  // towards the camera (which looks along +z)
  Eigen::Vector3d x = Eigen::Vector3d::UnitX() - normal_cam.x() * normal_cam;
  if (x.norm() < 1e-6) x = Eigen::Vector3d::UnitY() - normal_cam.y() * normal_cam;
  x.normalize();
  Eigen::Matrix3d axes;
  axes.col(0) = x;
  axes.col(1) = normal_cam.cross(x);
  axes.col(2) = normal_cam;
  return axes;
}

struct DepthHit {
  Eigen::Vector3d point_cam;
  Eigen::Vector3d normal_cam;
  int support = 0;
};

// The surface of the depth points in a window around the ray's pixel. A plane in the camera frame,
// n·X = 1, has an inverse depth linear in the normalised coordinates: 1/z = n·(x, y, 1). So the
// window's inverse depths are fitted by least squares as α + β x + γ y, which stays well posed at
// grazing incidence (where cutting the ray with a fitted 3-D plane does not), and n = (β, γ, α).
// The matcher's outliers (streaks beside a depth edge, a foreground's fattened border) are left
// out first: depths more than kInlierMads robust deviations from the window's median.
constexpr double kInlierMads = 3.0;
constexpr double kMinInlierBand = 0.005;  // of the median depth: a flat window keeps its noise

// The depth-map pixel that sees normalised point `xy`; nullopt outside the map.
std::optional<cv::Point> DepthPixel(const HitScene& scene, const Eigen::Vector2d& xy) {
  const Eigen::Vector2d px = scene.depth_camera.ProjectNormalized(xy);
  const int u = static_cast<int>(std::lround(px.x())), v = static_cast<int>(std::lround(px.y()));
  if (u < 0 || v < 0 || u >= scene.depth.cols || v >= scene.depth.rows) return std::nullopt;
  return cv::Point(u, v);
}

std::optional<DepthHit> HitDepth(const Eigen::Vector2d& ray_xy, const HitScene& scene, int window) {
  if (scene.depth.empty()) return std::nullopt;
  const std::optional<cv::Point> centre = DepthPixel(scene, ray_xy);
  if (!centre || !(scene.depth.at<float>(*centre) > 0.0f)) return std::nullopt;
  const int u = centre->x, v = centre->y;
  // The window's samples through the pinhole of the depth map (the window is small, so distortion
  // across it is negligible next to depth noise).
  struct Sample {
    Eigen::Vector2d xy;
    double z;
  };
  std::vector<Sample> samples;
  std::vector<double> zs;
  const int h = window / 2;
  for (int dv = -h; dv <= h; ++dv) {
    for (int du = -h; du <= h; ++du) {
      const int uu = u + du, vv = v + dv;
      if (uu < 0 || vv < 0 || uu >= scene.depth.cols || vv >= scene.depth.rows) continue;
      const float zz = scene.depth.at<float>(vv, uu);
      if (!(zz > 0.0f) || !std::isfinite(zz)) continue;
      samples.push_back({scene.depth_camera.PixelToNormalized({uu, vv}), zz});
      zs.push_back(zz);
    }
  }
  const double median = Median(zs);
  for (double& z : zs) z = std::abs(z - median);
  const double band = std::max(kInlierMads * 1.4826 * Median(zs), kMinInlierBand * median);
  Eigen::Matrix3d normal_matrix = Eigen::Matrix3d::Zero();
  Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
  int inliers = 0;
  for (const Sample& s : samples) {
    if (std::abs(s.z - median) > band) continue;
    const Eigen::Vector3d a(1.0, s.xy.x(), s.xy.y());
    normal_matrix += a * a.transpose();
    rhs += a / s.z;
    ++inliers;
  }
  const Eigen::Vector3d ray(ray_xy.x(), ray_xy.y(), 1.0);
  DepthHit hit;
  hit.support = inliers;
  // Too few samples, or samples along a line: the median depth stands, facing the camera.
  const Eigen::Vector3d coefficients = normal_matrix.ldlt().solve(rhs);
  const double inverse_depth = coefficients.dot(Eigen::Vector3d(1.0, ray_xy.x(), ray_xy.y()));
  const bool fitted =
      inliers >= 6 && coefficients.allFinite() && inverse_depth > 0.0 && std::abs(1.0 / inverse_depth - median) <= band;
  if (fitted) {
    hit.point_cam = ray / inverse_depth;
    hit.normal_cam = Eigen::Vector3d(coefficients(1), coefficients(2), coefficients(0)).normalized();
  } else {
    hit.point_cam = median * ray;
    hit.normal_cam = -Eigen::Vector3d::UnitZ();
  }
  return hit;
}

}  // namespace

absl::Status AnchorPlacerOptions::Check() const {
  if (!(plane_band > 0.0)) return InvalidField("plane_band", "must be > 0");
  if (!(support_radius > 0.0)) return InvalidField("support_radius", "must be > 0");
  if (min_plane_points < 3) return InvalidField("min_plane_points", "must be >= 3");
  if (min_support_points < 1) return InvalidField("min_support_points", "must be >= 1");
  if (!(depth_agreement >= 0.0)) return InvalidField("depth_agreement", "must be >= 0");
  if (depth_window < 3 || depth_window % 2 == 0) return InvalidField("depth_window", "must be odd and >= 3");
  if (!(sparse_radius_px > 0.0)) return InvalidField("sparse_radius_px", "must be > 0");
  if (min_sparse_points < 1) return InvalidField("min_sparse_points", "must be >= 1");
  return absl::OkStatus();
}

absl::StatusOr<AnchorHit> PlaceAnchor(const Eigen::Vector2d& ray_xy, const HitScene& scene,
                                      const AnchorPlacerOptions& options) {
  if (!ray_xy.allFinite()) return InvalidField("pixel", "is not finite");
  const Eigen::Vector3d ray = Eigen::Vector3d(ray_xy.x(), ray_xy.y(), 1.0).normalized();
  const Rigid3d world_from_cam = scene.cam_from_world.Inverse();

  // Plane hits, in the camera frame.
  std::vector<Eigen::Vector3d> points_cam;
  std::vector<double> depths;
  for (const Eigen::Vector3d& x : scene.points_world) {
    const Eigen::Vector3d p = scene.cam_from_world * x;
    if (p.z() <= 0.0) continue;
    points_cam.push_back(p);
    depths.push_back(p.z());
  }
  std::optional<AnchorHit> plane_hit;
  std::string plane_note = "no dominant plane among the map points in view";
  if (static_cast<int>(points_cam.size()) >= options.min_plane_points) {
    const double scale = Median(depths);
    DominantPlaneOptions search;
    search.inlier_band = options.plane_band * scale;
    search.min_points = options.min_plane_points;
    search.seed = options.seed;
    const double radius = options.support_radius * scale;
    for (const DominantPlane& found : FindDominantPlanes(points_cam, search)) {
      if (!SpreadsInTwoDirections(points_cam, found.inliers)) continue;
      const double denom = found.plane.normal.dot(ray);
      if (std::abs(denom) < 1e-9) continue;
      const double s = -found.plane.offset / denom;  // hit = s * ray
      if (!(s > 0.0)) continue;
      const Eigen::Vector3d hit = s * ray;
      int support = 0;
      for (int i : found.inliers) support += (points_cam[i] - hit).norm() <= radius ? 1 : 0;
      if (support < options.min_support_points) {
        plane_note = absl::StrFormat("the ray meets a plane of %zu map points where it has %d within %.3g (%d needed)",
                                     found.inliers.size(), support, radius, options.min_support_points);
        continue;
      }
      if (plane_hit && plane_hit->distance <= s) continue;
      AnchorHit a;
      a.distance = s;
      a.support = static_cast<int>(found.inliers.size());
      a.surface = "plane";
      a.world_from_anchor = world_from_cam * Rigid3d(SurfaceAxes(found.plane.normal), hit);
      a.note = absl::StrFormat("on a plane of %zu map points (%d around the hit), %.3g along the ray",
                               found.inliers.size(), support, s);
      plane_hit = a;
    }
  } else {
    plane_note =
        absl::StrFormat("%zu map points in view, %d needed for a plane", points_cam.size(), options.min_plane_points);
  }

  std::optional<DepthHit> depth_hit = HitDepth(ray_xy, scene, options.depth_window);
  std::string sparse_note;
  if (depth_hit) {
    // The map points seen next to the tap (triangulated over many views) check the dense depth,
    // which a matcher can get locally wrong or biased (a pair with a poor baseline): where their
    // depths differ from the dense depth at their own pixels by a median factor beyond
    // `depth_agreement`, the tap's depth is corrected by that factor. A ratio and not a distance,
    // so that a slanted surface, whose map points beside the tap lie nearer or farther than the
    // tap itself, is not taken for a wrong depth.
    const double radius = options.sparse_radius_px / scene.depth_camera.fx;
    std::vector<double> ratios;
    for (const Eigen::Vector3d& p : points_cam) {
      const Eigen::Vector2d xy = p.head<2>() / p.z();
      if ((xy - ray_xy).norm() > radius) continue;
      const std::optional<cv::Point> at = DepthPixel(scene, xy);
      if (!at) continue;
      const float dense = scene.depth.at<float>(*at);
      if (dense > 0.0f && std::isfinite(dense)) ratios.push_back(p.z() / dense);
    }
    if (static_cast<int>(ratios.size()) >= options.min_sparse_points) {
      const double factor = Median(ratios), dense = depth_hit->point_cam.norm();
      if (std::abs(factor - 1.0) > options.depth_agreement) {
        depth_hit->point_cam *= factor;
        sparse_note = absl::StrFormat(", corrected by %zu map points beside the tap (the dense depth said %.3g)",
                                      ratios.size(), dense);
      }
    }
  }
  if (depth_hit) {
    const double s = depth_hit->point_cam.norm();
    if (!plane_hit || std::abs(s - plane_hit->distance) > options.depth_agreement * plane_hit->distance) {
      AnchorHit a;
      a.distance = s;
      a.support = depth_hit->support;
      a.surface = "depth";
      a.world_from_anchor = world_from_cam * Rigid3d(SurfaceAxes(depth_hit->normal_cam), depth_hit->point_cam);
      a.note = plane_hit
                   ? absl::StrFormat("on the depth surface, %.3g along the ray%s, off the plane hit at %.3g", s,
                                     sparse_note, plane_hit->distance)
                   : absl::StrFormat("on the depth surface, %.3g along the ray%s (%s)", s, sparse_note, plane_note);
      return a;
    }
  }
  if (plane_hit) return *plane_hit;
  return absl::FailedPreconditionError(
      absl::StrFormat("nothing to place the anchor on: %s; %s", plane_note,
                      scene.depth.empty() ? "no depth map yet" : "no depth at that pixel"));
}

}  // namespace marrt
