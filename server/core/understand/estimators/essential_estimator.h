// The essential-matrix estimator of the Scene Understander (thesis 4.4.3–4.4.5: HyGe's 5-point
// hypotheses, HypE's Sampson residual, the Solver's non-minimal refinement), implementing the
// RobustEstimator / RefinableEstimator concept of estimator.h so that every robust scheme
// (RANSAC, Preemptive RANSAC with Nistér's or BRUMA preemption, …) can run on it.
//
// Observations are correspondences ref[i] ↔ cur[i] in normalised image coordinates; a model is
// E with cur ᵀ·E·ref = 0, i.e. E = [t]ₓ·R for cur_from_ref = (R, t). The residual is the squared
// Sampson distance in normalised units (thresholds are px / focal, squared). Refine decomposes E
// by cheirality on the inliers and polishes the pose with Levenberg–Marquardt on the Sampson error
// (relative_pose_refiner.h).
//
// It is also a MultiGeneratorEstimator (hypothesis_generator.h), so VALEN can give each Local
// Estimation Node its own generator: kFivePoint (5 points), kEightPoint (8 points, linear) or
// kHomography (4 coplanar points: the essential matrices of the homography's decompositions).
//
// Complexity: Estimate O(1) (solvers/essential_5pt.h), SquaredResidual O(1), Refine O(I·N).
#pragma once

#include <span>
#include <vector>

#include <Eigen/Core>

#include "server/core/understand/relative_pose_refiner.h"

namespace marrt {

class EssentialEstimator {
 public:
  using Model = Eigen::Matrix3d;
  static constexpr int kMinSampleSize = 5;
  // Generator ids for Estimate(sample, generator, models), with the sample size each needs.
  static constexpr int kFivePoint = 0, kEightPoint = 1, kHomography = 2;
  static constexpr int SampleSize(int generator) {
    return generator == kEightPoint ? 8 : generator == kHomography ? 4 : 5;
  }

  // Views `ref` and `cur` (equal sizes; see correspondence_check.h): they must outlive the estimator.
  EssentialEstimator(std::span<const Eigen::Vector2d> ref, std::span<const Eigen::Vector2d> cur,
                     const RelativePoseRefinerOptions& refiner = {});

  int NumObservations() const { return static_cast<int>(ref_.size()); }

  // Replaces `models` with the (up to 10) essential matrices of the 5-correspondence sample.
  void Estimate(std::span<const int> sample, std::vector<Model>* models) const { Estimate(sample, kFivePoint, models); }
  // Replaces `models` with the hypotheses of `generator` from the first SampleSize(generator)
  // observations of `sample`; none for an unknown generator or a short sample.
  void Estimate(std::span<const int> sample, int generator, std::vector<Model>* models) const;

  double SquaredResidual(const Model& e, int observation) const;

  // Refines E on at least six inliers; false leaves it unchanged.
  bool Refine(std::span<const int> inliers, Model* e) const;

 private:
  std::span<const Eigen::Vector2d> ref_, cur_;
  RelativePoseRefinerOptions refiner_;
};

}  // namespace marrt
