// Camera pose from 2D-3D correspondences against the map (thesis 4.4.3–4.4.6 applied to
// tracking): P3P hypotheses inside the session's robust scheme (Preemptive RANSAC with BRUMA by
// default; robust_estimation.h), the winner refined by Levenberg–Marquardt on the reprojection
// error of its inliers. Given a predicted pose (tracking's motion model), the prediction is scored
// and refined first and kept when it explains nearly every correspondence, so that tracking at
// high inlier ratios draws no hypotheses. Complexity: the scheme's tests (none when the prediction
// is kept) plus O(I·N) refinement.
#pragma once

#include <optional>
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
  // With a predicted pose (tracking's motion model), the prediction is scored on every
  // correspondence and refined first, and kept when it explains at least this fraction of them
  // (and min_inliers): at tracking's high inlier ratios no hypothesis is drawn. Otherwise (a jerk
  // the prediction missed, many mismatches) the robust scheme runs as it would without one.
  // In (0, 1]; 1 keeps a prediction only when every correspondence agrees.
  double prior_min_inlier_ratio = 0.8;
  bool use_prediction = true;  // false: the robust scheme on every frame (the previous method)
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
  bool from_prediction = false;  // the refined prediction was kept; no hypotheses were drawn
};

class PnpEstimator {
 public:
  explicit PnpEstimator(const PnpOptions& options) : options_(options) {}

  // `points_world` and their normalised (undistorted) observations `xy`; `predicted`: the
  // camera's predicted cam_from_world, if any (see prior_min_inlier_ratio).
  PnpResult Estimate(const std::vector<Eigen::Vector3d>& points_world, const std::vector<Eigen::Vector2d>& xy,
                     const CameraIntrinsics& camera, const std::optional<Rigid3d>& predicted = std::nullopt) const;

 private:
  PnpOptions options_;
};

}  // namespace marrt
