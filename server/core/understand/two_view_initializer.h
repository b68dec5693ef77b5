// Two-view initialisation (thesis 4.4.3–4.4.6 on the first pair: HyGe + HypE + PosEst): the
// essential matrix (5-point) and a homography (4-point) between a reference frame and the
// current one, each from the session's robust scheme (Preemptive RANSAC with BRUMA by default;
// robust_estimation.h), then the Pose Estimator: GRIC picks E or H so that planar scenes
// initialise too, the decomposition is disambiguated by cheirality, and the inliers are
// triangulated into the first map. The reference camera defines the world frame (OCoST) and the
// baseline has length 1 until the scale is calibrated. A pair without enough parallax (pure
// rotation, a far or tiny motion), or a degenerate one, is refused with the reason, never
// turned into a pose.
// Complexity: the scheme's tests (≈ Σ B_i·H_i, appendix D) for each model, O(N) triangulation.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "server/core/camera/camera_intrinsics.h"
#include "server/core/understand/robust_estimation.h"
#include "server/core/util/rigid3.h"

namespace marrt {

struct TwoViewInitializerOptions {
  // Inlier bound on the Sampson correction, pixels (converted with the focal length).
  double ransac_threshold_px = 1.0;
  int min_correspondences = 50;
  int min_inliers = 40;
  // Parallax of the 50th best triangulated point (pose_estimator.h); below it the pair is
  // degenerate. The same bound in pixels at the camera's focal length applies too, whichever is
  // wider: a pair's depth precision is set by its parallax in pixels, so a low-resolution camera
  // needs a wider angle (at 640x480 and a 500 px focal length 8 px is 0.92 deg, under 1 deg;
  // at 320x240 it is 1.8 deg).
  double min_parallax_deg = 1.0;
  double min_parallax_px = 8.0;
  // The bound in degrees for a camera of this focal length: the wider of the two.
  double MinParallaxDeg(double focal_px) const;
  double max_reprojection_px = 2.0;
  // The 5-point solver gives ~4.7 essential matrices a sample, so M hypotheses are ~M/4.7
  // samples: 2000 keep an all-inlier sample likely at high outlier rates. Initialisation runs
  // once per map, so the cost (~2 ms) does not matter.
  RobustEstimationOptions robust = [] {
    RobustEstimationOptions o;
    o.hypotheses = 2000;
    return o;
  }();
  absl::Status Check() const;
};

struct TwoViewResult {
  bool success = false;
  std::string reason;  // why it failed, for the response and the logs
  Rigid3d cur_from_ref;
  bool planar = false;  // the homography won the model selection
  int inliers = 0;
  double parallax_deg = 0.0;
  int64_t tests = 0;  // hypothesis × observation tests of both robust runs
  // For each triangulated correspondence: its index in the input and its position in the
  // reference camera frame.
  std::vector<int> point_indices;
  std::vector<Eigen::Vector3d> points_ref;
};

class TwoViewInitializer {
 public:
  explicit TwoViewInitializer(const TwoViewInitializerOptions& options) : options_(options) {}

  // `ref` and `cur` are normalised (undistorted) image coordinates of the same features.
  TwoViewResult Initialize(const std::vector<Eigen::Vector2d>& ref, const std::vector<Eigen::Vector2d>& cur,
                           const CameraIntrinsics& camera) const;

  // The initialiser's parallax bound (MinParallaxDeg) as a displacement in pixels at `focal_px`:
  // what a caller's cheaper gate compares image motion with before running Initialize.
  double MinParallaxPx(double focal_px) const;
  // The parallax a pair is judged by, from per-point parallaxes (any unit): the
  // PoseEstimatorOptions::parallax_rank-th largest, or the median-rank one of fewer than twice
  // as many points; 0 for fewer than two.
  static double JudgedParallax(std::vector<double> parallax);

 private:
  TwoViewInitializerOptions options_;
};

}  // namespace marrt
