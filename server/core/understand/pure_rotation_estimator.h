// Camera rotation between two views of a camera that turned without moving (thesis 4.4.3–4.4.6
// on a degenerate pair): 2-point rotation hypotheses inside the session's robust scheme
// (Preemptive RANSAC with BRUMA by default; robust_estimation.h), the winner refined on its
// inliers. It succeeds only when the rotation explains nearly every correspondence: then the pair
// has no parallax to triangulate from and the rotation is the camera's motion (the tracker's
// ROTATION_ONLY poses before a map exists). Each correspondence's rotation-compensated
// displacement is its parallax in pixels, what decides whether a two-view initialisation can
// succeed. Complexity: the scheme's tests plus O(N).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "server/core/camera/camera_intrinsics.h"
#include "server/core/understand/robust_estimation.h"

namespace marrt {

struct PureRotationOptions {
  // Inlier bound on the transfer error, pixels (converted with the focal length).
  double reprojection_px = 2.0;
  // The rotation must explain at least this fraction of the correspondences, and this many.
  double min_inlier_ratio = 0.8;
  int min_inliers = 30;
  // A 2-point sample is all inliers with probability ~(1-e)²: 100 hypotheses are plenty at the
  // low outlier rates of KLT tracks.
  RobustEstimationOptions robust = [] {
    RobustEstimationOptions o;
    o.hypotheses = 100;
    return o;
  }();
  absl::Status Check() const;
};

struct PureRotationResult {
  bool success = false;
  std::string reason;
  Eigen::Matrix3d cur_from_ref = Eigen::Matrix3d::Identity();  // meaningful when a winner was found
  std::vector<int> inliers;
  double inlier_ratio = 0.0;
  // Every correspondence's rotation-compensated displacement |cur - π(R·ref)|, pixels (empty
  // when no rotation was found).
  std::vector<double> parallax_px;
  int64_t tests = 0;
};

class PureRotationEstimator {
 public:
  explicit PureRotationEstimator(const PureRotationOptions& options) : options_(options) {}

  // `ref` and `cur` are normalised (undistorted) image coordinates of the same features.
  PureRotationResult Estimate(const std::vector<Eigen::Vector2d>& ref, const std::vector<Eigen::Vector2d>& cur,
                              const CameraIntrinsics& camera) const;

 private:
  PureRotationOptions options_;
};

}  // namespace marrt
