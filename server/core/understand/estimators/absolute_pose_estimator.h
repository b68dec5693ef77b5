// The absolute-pose estimator of the Scene Understander (thesis 4.4.3–4.4.5 applied to tracking:
// HyGe's P3P hypotheses, HypE's reprojection residual, the Solver's Levenberg–Marquardt
// refinement), implementing the RobustEstimator / RefinableEstimator concept of estimator.h so that
// PnP against the map runs on the same robust schemes as the two-view models.
//
// Observations are map points points_world[i] seen at normalised image coordinates xy[i]; a model
// is cam_from_world. The residual is the squared reprojection error in normalised units
// (kInvalidSquaredResidual for a point behind the camera). Refine minimises the reprojection error
// of the inliers under a Cauchy loss (solvers/absolute_pose_refiner.h).
//
// Complexity: Estimate O(1) (solvers/p3p.h), SquaredResidual O(1), Refine O(I·N).
#pragma once

#include <span>
#include <vector>

#include <Eigen/Core>

#include "server/core/understand/solvers/absolute_pose_refiner.h"
#include "server/core/util/rigid3.h"

namespace marrt {

class AbsolutePoseEstimator {
 public:
  using Model = Rigid3d;  // cam_from_world
  static constexpr int kMinSampleSize = 3;

  // Views `points_world` and `xy` (equal sizes): they must outlive the estimator.
  AbsolutePoseEstimator(std::span<const Eigen::Vector3d> points_world, std::span<const Eigen::Vector2d> xy,
                        const AbsolutePoseRefinerOptions& refiner = {});

  int NumObservations() const { return static_cast<int>(xy_.size()); }

  // Replaces `models` with the (up to four) P3P poses of the 3-correspondence sample.
  void Estimate(std::span<const int> sample, std::vector<Model>* models) const;

  double SquaredResidual(const Model& cam_from_world, int observation) const;

  // Refines the pose on at least three inliers; false leaves it unchanged.
  bool Refine(std::span<const int> inliers, Model* cam_from_world) const;

 private:
  std::span<const Eigen::Vector3d> points_world_;
  std::span<const Eigen::Vector2d> xy_;
  AbsolutePoseRefinerOptions refiner_;
};

}  // namespace marrt
