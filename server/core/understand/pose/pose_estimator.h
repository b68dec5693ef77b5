// The Pose Estimator, PosEst (thesis 4.4.6; complexity 5.4.6: constant per hypothesis plus the
// linear cost of checking it on the observations): turns the winner hypotheses of the two-view
// robust estimation into a relative pose, without ambiguity, or says why it cannot.
//
//   1. E versus H: with both winners given, GRIC (model_selection.h) decides whether the scene is
//      general (essential matrix) or planar / a pure rotation (homography).
//   2. Decomposition: the four (R, t) of E decided by cheirality (essential_decomposition.h), or
//      the physically valid decomposition of H (homography_decomposition.h).
//   3. Checks: enough inliers, a clear winner among the candidates, the inliers triangulating in
//      front of both cameras with enough parallax (triangulation.h).
//
// Input is normalised image coordinates of the reference (world, OCoST) and current views; the
// pose is cur_from_ref with a unit baseline. Errors: kInvalidArgument for malformed input (sizes,
// NaN/inf, too few correspondences, a non-finite model), naming the field; kFailedPrecondition for
// data that cannot give a pose (repeated or collinear points, coplanar points handed to the
// essential model, pure rotation, too little parallax, an ambiguous decomposition, too few
// inliers). Never a silent wrong pose.
//
// Complexity: O(N) residuals, O(N) triangulations (a few dozen for the cheirality vote).
#pragma once

#include <span>
#include <vector>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "server/core/understand/pose/model_selection.h"
#include "server/core/util/rigid3.h"

namespace marrt {

struct PoseEstimatorOptions {
  // Inlier bound on the correspondence's correction, normalised units (px / focal): the Sampson
  // distance for E; for H, half the root of the symmetric transfer error, bounded at the same
  // confidence (√(5.99 / 3.84) times this; estimators/residuals.h). It should be at least twice
  // the noise's standard deviation: a tighter bound drops so many true inliers that neither the
  // pose's accuracy nor the coplanarity test below can be relied on.
  double inlier_threshold = 1.0 / 500.0;
  // Noise standard deviation for GRIC, normalised units.
  double noise_sigma = 0.5 / 500.0;
  int min_inliers = 15;
  // The chosen decomposition must put at least this fraction of the inliers in front of both
  // cameras; for E the runner-up at most `max_ambiguity` times as many as the winner.
  double min_in_front_ratio = 0.9;
  double max_ambiguity = 0.7;
  // For H the runner-up is the other physically plausible decomposition, which fails only for the
  // rays that miss its plane: it is refuted when it puts at least this fraction of the inliers
  // behind a camera (beyond the winner's count); otherwise the motion is reported as ambiguous.
  double min_refuting_ratio = 0.05;
  // Coplanarity test of the essential path: a homography fitted to E's inliers that explains
  // this fraction of them means E is ambiguous (planar scene or pure rotation).
  double max_planar_ratio = 0.9;
  // ... or when the inliers off that homography's plane are no more than chance explains: a
  // five-point winner on a plane is the member of a two-parameter family that catches the most
  // outliers, and a count of them that random correspondences reach with probability above
  // this is not taken as structure off the plane.
  double off_plane_chance = 1e-9;
  // Triangulation checks on the inliers, and the parallax below which the pair is refused: that
  // of the parallax_rank-th best triangulated point (ORB-SLAM's choice: 50 points seen under a
  // degree or more make a map, however many distant ones the view also holds), or the median of
  // fewer than 2·parallax_rank points.
  double max_reprojection = 2.0 / 500.0;
  double min_parallax_deg = 1.0;
  int parallax_rank = 50;

  absl::Status Check() const;
};

struct TwoViewPose {
  TwoViewModel model = TwoViewModel::kEssential;
  Rigid3d cur_from_ref;  // ‖translation‖ = 1
  // Homography model only: the plane's unit normal in the reference frame, towards the camera,
  // and its distance from the reference camera in baseline units.
  Eigen::Vector3d plane_normal_ref = Eigen::Vector3d::Zero();
  double plane_distance = 0.0;
  // Correspondences consistent with the chosen model, and those of them triangulated in front of
  // both cameras with their positions in the reference frame.
  std::vector<int> inliers;
  std::vector<int> point_indices;
  std::vector<Eigen::Vector3d> points_ref;
  double parallax_deg = 0.0;
  // Model selection scores (0 when no selection ran).
  double gric_essential = 0.0;
  double gric_homography = 0.0;
};

class PoseEstimator {
 public:
  // `options` must pass Check().
  explicit PoseEstimator(const PoseEstimatorOptions& options);

  // The pose from an essential matrix (curᵀ·E·ref = 0); refuses coplanar inliers.
  absl::StatusOr<TwoViewPose> FromEssential(const Eigen::Matrix3d& e, std::span<const Eigen::Vector2d> ref,
                                            std::span<const Eigen::Vector2d> cur) const;

  // The pose from a homography (cur ~ H·ref).
  absl::StatusOr<TwoViewPose> FromHomography(const Eigen::Matrix3d& h, std::span<const Eigen::Vector2d> ref,
                                             std::span<const Eigen::Vector2d> cur) const;

  // GRIC picks E or H, then the pose from the chosen one; E's inliers that turn out coplanar
  // send it to H all the same (on a plane E has an equally good twin).
  absl::StatusOr<TwoViewPose> FromBest(const Eigen::Matrix3d& e, const Eigen::Matrix3d& h,
                                       std::span<const Eigen::Vector2d> ref,
                                       std::span<const Eigen::Vector2d> cur) const;

 private:
  // The essential path. When a homography explains E's inliers (coplanar points or a pure
  // rotation) it refuses, or with `planar_fallback` hands over to the homography path.
  absl::StatusOr<TwoViewPose> EssentialPose(const Eigen::Matrix3d& e, std::span<const Eigen::Vector2d> ref,
                                            std::span<const Eigen::Vector2d> cur,
                                            const Eigen::Matrix3d* planar_fallback) const;
  // Triangulates the inliers with the chosen pose and applies the parallax check.
  absl::Status Triangulate(std::span<const Eigen::Vector2d> ref, std::span<const Eigen::Vector2d> cur,
                           TwoViewPose* pose) const;

  PoseEstimatorOptions options_;
};

}  // namespace marrt
