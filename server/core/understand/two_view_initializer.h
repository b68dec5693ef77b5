// Two-view initialisation (thesis 4.4.3–4.4.6: HyGe + HypE + PosEst on the first pair): the
// essential matrix between a reference frame and the current one from robust estimation, the
// four (R, t) disambiguated by cheirality, and the inliers triangulated into the first map. The
// reference camera defines the world frame (OCoST) and the baseline has length 1 until the scale
// is calibrated. A pair without enough parallax (pure rotation, a far or tiny motion) is refused
// with the reason, never turned into a pose.
//
// This first version estimates E with OpenCV's USAC (RANSAC with local optimisation); the Scene Understander's own Preemptive
// RANSAC / BRUMA replace it behind the same interface.
// Complexity: O(M·N) hypothesis tests for M hypotheses and N correspondences, O(N) triangulation.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "server/core/util/rigid3.h"

namespace marrt {

struct TwoViewInitializerOptions {
  // Sampson threshold, pixels (converted to normalised units with the focal length).
  double ransac_threshold_px = 1.0;
  double confidence = 0.999;
  int min_correspondences = 50;
  int min_inliers = 40;
  // Fraction of inliers that must triangulate in front of both cameras with good reprojection.
  double min_triangulated_ratio = 0.6;
  // Median parallax angle of the triangulated points; below it the pair is degenerate.
  double min_median_parallax_deg = 1.0;
  double max_reprojection_px = 2.0;
  uint64_t seed = 0;
  absl::Status Check() const;
};

struct TwoViewResult {
  bool success = false;
  std::string reason;  // why it failed, for the response and the logs
  Rigid3d cur_from_ref;
  int inliers = 0;
  double median_parallax_deg = 0.0;
  // For each triangulated correspondence: its index in the input and its position in the
  // reference camera frame.
  std::vector<int> point_indices;
  std::vector<Eigen::Vector3d> points_ref;
};

class TwoViewInitializer {
 public:
  explicit TwoViewInitializer(const TwoViewInitializerOptions& options) : options_(options) {}

  // `ref` and `cur` are normalised image coordinates of the same features; `focal_px` converts
  // pixel thresholds.
  TwoViewResult Initialize(const std::vector<Eigen::Vector2d>& ref, const std::vector<Eigen::Vector2d>& cur,
                           double focal_px) const;

 private:
  TwoViewInitializerOptions options_;
};

}  // namespace marrt
