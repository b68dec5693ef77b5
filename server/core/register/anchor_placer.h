// Register, anchors (thesis 4.5.2): where a client's tap lands in the world. The ray through the
// tapped pixel is cut with the dominant planes of the map points in view (sequential RANSAC,
// understand/dominant_planes.h) and with the frame's dense depth (DeEst, reprojected into the
// frame); the anchor is placed at the hit and stays fixed in the world frame from then on.
//
// Choice: the nearest plane hit in front of the camera that has map points of its plane around it
// (within `support_radius` of the hit) wins where the dense depth at the pixel agrees with it
// (within `depth_agreement`) or is unknown; where the depth disagrees, the depth point wins — it
// measures that very pixel (a tap on a box on the table lands on the box; a plane fitted across
// unrelated points does not catch the tap). With neither, the placement fails and says why.
// Orientation: the anchor's z axis is the surface normal, pointing to the camera's side; its x
// axis is the camera's x axis projected onto the surface (a model placed on a table faces the
// user); y = z × x. On depth alone the point and the normal are those of the local depth surface:
// a plane fitted to the inverse depths of a small window, the matcher's outliers left out (beside
// a depth edge a window holds streaks of the other side). The map points seen beside the tap check
// that depth (the matcher can be locally wrong or biased; points triangulated over many views are
// not): where their depths and the dense depths at their pixels differ by a median factor beyond
// `depth_agreement`, the tap's depth is scaled by it.
//
// Complexity: O(R·I·P) for the plane search over P map points in view, O(w²) for the depth window.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "server/core/camera/camera_intrinsics.h"
#include "server/core/util/rigid3.h"

namespace marrt {

struct AnchorPlacerOptions {
  // Plane inlier band and support radius, as fractions of the median depth of the points in view.
  double plane_band = 0.01;
  double support_radius = 0.15;
  int min_plane_points = 25;   // a dominant plane needs this many map points
  int min_support_points = 5;  // map points of the plane within the support radius of the hit
  // The depth point wins when it lies off the plane hit by more than this fraction of its distance.
  double depth_agreement = 0.05;
  // Odd: the window of depth pixels whose surface gives the hit and the normal. Over twice the
  // matcher's block (DepthEstimatorOptions::block_size, 5), so that beside a depth edge, where the
  // matcher's block straddles both sides, most of the window's samples lie beyond its reach.
  int depth_window = 11;
  // Map points within this many depth-map pixels of the tap check the dense depth there; with
  // at least `min_sparse_points` of them, their median distance replaces a dense depth that is
  // off by more than `depth_agreement`.
  double sparse_radius_px = 12.0;
  int min_sparse_points = 3;
  uint64_t seed = 1;

  absl::Status Check() const;
};

// What a placement sees of one frame.
struct HitScene {
  Rigid3d cam_from_world;
  std::vector<Eigen::Vector3d> points_world;  // map points in view
  cv::Mat depth;                              // CV_32F z in this camera (0: unknown); may be empty
  CameraIntrinsics depth_camera;              // the camera at the depth map's size
};

struct AnchorHit {
  Rigid3d world_from_anchor;
  double distance = 0.0;  // along the ray from the camera centre, in map units
  int support = 0;        // plane map points (plane hit) or depth pixels (depth hit)
  std::string surface;    // "plane" or "depth"
  std::string note;       // the choice in words, for the response
};

// `ray_xy`: the tapped pixel in normalised undistorted coordinates of the frame's camera.
// FailedPrecondition when nothing is hit (no plane with support there, no depth), with the reason.
absl::StatusOr<AnchorHit> PlaceAnchor(const Eigen::Vector2d& ray_xy, const HitScene& scene,
                                      const AnchorPlacerOptions& options = {});

}  // namespace marrt
