// Camera pose from 2D-3D correspondences against the map (thesis 4.4.3–4.4.6 applied to
// tracking): robust PnP, then motion-only Levenberg–Marquardt refinement on the inliers.
// This first version uses OpenCV's solvePnPRansac (AP3P minimal solver); the Scene
// Understander's P3P inside Preemptive RANSAC replaces it behind the same interface.
// Complexity: O(M·N) hypothesis tests, O(I·N) refinement.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "server/core/util/rigid3.h"

namespace marrt {

struct PnpOptions {
  double reprojection_px = 2.0;
  int max_iterations = 200;
  double confidence = 0.999;
  int min_inliers = 15;
  absl::Status Check() const;
};

struct PnpResult {
  bool success = false;
  std::string reason;
  Rigid3d cam_from_world;
  std::vector<int> inliers;  // indices into the input
};

class PnpEstimator {
 public:
  explicit PnpEstimator(const PnpOptions& options) : options_(options) {}

  // `points_world` and normalised observations `xy`; `focal_px` converts pixel thresholds.
  PnpResult Estimate(const std::vector<Eigen::Vector3d>& points_world, const std::vector<Eigen::Vector2d>& xy,
                     double focal_px) const;

 private:
  PnpOptions options_;
};

}  // namespace marrt
