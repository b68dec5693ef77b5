// The fundamental-matrix estimator of the Scene Understander (thesis 4.4.3–4.4.5: HyGe's 8-point
// hypotheses, HypE's Sampson residual), implementing the RobustEstimator / RefinableEstimator
// concept of estimator.h — the uncalibrated counterpart of EssentialEstimator, and the generator
// VALEN may run in a Local Estimation Node.
//
// Observations are correspondences ref[i] ↔ cur[i] (normalised image coordinates in marrt, though
// any units work); a model is F with curᵀ·F·ref = 0, rank 2. The residual is the squared Sampson
// distance in the observations' units. Refine re-solves the normalised 8-point least squares on
// all the inliers (linear, non-minimal).
//
// Complexity: Estimate O(1), SquaredResidual O(1), Refine O(N).
#pragma once

#include <span>
#include <vector>

#include <Eigen/Core>

namespace marrt {

class FundamentalEstimator {
 public:
  using Model = Eigen::Matrix3d;
  static constexpr int kMinSampleSize = 8;

  // Views `ref` and `cur` (equal sizes): they must outlive the estimator.
  FundamentalEstimator(std::span<const Eigen::Vector2d> ref, std::span<const Eigen::Vector2d> cur);

  int NumObservations() const { return static_cast<int>(ref_.size()); }

  // Replaces `models` with the (at most one) fundamental matrix of the 8-correspondence sample.
  void Estimate(std::span<const int> sample, std::vector<Model>* models) const;

  double SquaredResidual(const Model& f, int observation) const;

  // The 8-point least-squares solution on all the inliers (at least eight); false leaves F unchanged.
  bool Refine(std::span<const int> inliers, Model* f) const;

 private:
  std::span<const Eigen::Vector2d> ref_, cur_;
};

}  // namespace marrt
