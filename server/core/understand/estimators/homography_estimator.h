// The homography estimator of the Scene Understander (thesis 4.4.3–4.4.5: HyGe's 4-point
// hypotheses, HypE's symmetric transfer residual), implementing the RobustEstimator /
// RefinableEstimator concept of estimator.h. Its winner is what the Pose Estimator decomposes when
// model selection finds the scene planar (pose/model_selection.h, pose/homography_decomposition.h).
//
// Observations are correspondences ref[i] ↔ cur[i] in normalised image coordinates; a model holds
// H with cur ~ H·ref and its inverse (computed once per hypothesis, not once per test). The
// residual is the symmetric transfer error ‖cur − H·ref‖² + ‖ref − H⁻¹·cur‖² in normalised units:
// about four times the squared Sampson-like correction of the correspondence, so the squared
// threshold that suits the essential model should be multiplied by four here.
// Refine re-solves the normalised DLT on all the inliers.
//
// Complexity: Estimate O(1), SquaredResidual O(1), Refine O(N).
#pragma once

#include <span>
#include <vector>

#include <Eigen/Core>

namespace marrt {

struct HomographyModel {
  Eigen::Matrix3d cur_from_ref = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d ref_from_cur = Eigen::Matrix3d::Identity();

  // A model from H (cur ~ H·ref); false when H is not invertible.
  static bool FromMatrix(const Eigen::Matrix3d& cur_from_ref, HomographyModel* model);
};

class HomographyEstimator {
 public:
  using Model = HomographyModel;
  static constexpr int kMinSampleSize = 4;

  // Views `ref` and `cur` (equal sizes): they must outlive the estimator.
  HomographyEstimator(std::span<const Eigen::Vector2d> ref, std::span<const Eigen::Vector2d> cur);

  int NumObservations() const { return static_cast<int>(ref_.size()); }

  // Replaces `models` with the (at most one) homography of the 4-correspondence sample.
  void Estimate(std::span<const int> sample, std::vector<Model>* models) const;

  double SquaredResidual(const Model& h, int observation) const;

  // The DLT least-squares solution on all the inliers (at least four); false leaves H unchanged.
  bool Refine(std::span<const int> inliers, Model* h) const;

 private:
  std::span<const Eigen::Vector2d> ref_, cur_;
};

}  // namespace marrt
