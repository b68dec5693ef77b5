// Camera pose from 2D-3D correspondences against the map (thesis 4.4.3–4.4.6 applied to
// tracking): P3P hypotheses inside the session's robust scheme (Preemptive RANSAC with BRUMA by
// default; robust_estimation.h), the winner refined by Levenberg–Marquardt on the reprojection
// error of its inliers. Complexity: the scheme's tests plus O(I·N) refinement.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "server/core/camera/camera_intrinsics.h"
#include "server/core/understand/robust_estimation.h"
#include "server/core/util/rigid3.h"

namespace marrt {

struct PnpOptions {
  double reprojection_px = 2.0;
  int min_inliers = 15;
  RobustEstimationOptions robust = [] {
    RobustEstimationOptions o;
    o.hypotheses = 200;
    return o;
  }();
  absl::Status Check() const;
};

struct PnpResult {
  bool success = false;
  std::string reason;
  Rigid3d cam_from_world;
  std::vector<int> inliers;  // indices into the input
  int64_t tests = 0;
};

class PnpEstimator {
 public:
  explicit PnpEstimator(const PnpOptions& options) : options_(options) {}

  // `points_world` and their normalised (undistorted) observations `xy`.
  PnpResult Estimate(const std::vector<Eigen::Vector3d>& points_world, const std::vector<Eigen::Vector2d>& xy,
                     const CameraIntrinsics& camera) const;

 private:
  PnpOptions options_;
};

}  // namespace marrt
