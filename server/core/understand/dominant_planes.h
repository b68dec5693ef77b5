// Dominant planes among 3-D map points by sequential RANSAC on PlaneEstimator (thesis 4.4.3–4.4.5
// applied to the map): the largest plane first, its inliers removed, then the next. Used by SCal
// (the ground under the camera, pipeline/scale_calibrator.h) and by the Register's anchors
// (register/anchor_placer.h).
//
// Complexity: O(R·I·P) for R rounds of I RANSAC iterations over P points.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "server/core/understand/estimators/plane_estimator.h"

namespace marrt {

struct DominantPlaneOptions {
  double inlier_band = 0.01;  // point-to-plane distance of an inlier, in the points' units
  int min_points = 25;        // a plane needs this many inliers; the search stops below it
  int max_planes = 6;
  int ransac_iterations = 500;
  uint64_t seed = 1;  // round r uses seed + r
};

struct DominantPlane {
  Plane3d plane;
  std::vector<int> inliers;  // indices into the points, ascending
};

// In the order found (largest first). Empty when no plane holds `min_points`.
std::vector<DominantPlane> FindDominantPlanes(std::span<const Eigen::Vector3d> points,
                                              const DominantPlaneOptions& options);

// Whether `inliers` spread in two directions: the second principal extent at least a tenth of
// the first (points along one line fit a sheaf of planes).
bool SpreadsInTwoDirections(std::span<const Eigen::Vector3d> points, const std::vector<int>& inliers);

}  // namespace marrt
