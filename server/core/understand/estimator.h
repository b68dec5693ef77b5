// The estimator concept every robust scheme of the Scene Understander works over (thesis 4.4.3–
// 4.4.5: HyGe generates hypotheses from samples, HypE scores them against observations). A
// scheme (RANSAC, Preemptive RANSAC with Nistér's or BRUMA preemption, breadth-first, time
// budget) is written once against this concept and reused by every model: essential matrix
// (5-point), fundamental (8-point), homography (4-point), absolute pose (P3P).
//
//   struct MyEstimator {
//     using Model = ...;
//     static constexpr int kMinSampleSize = ...;
//     int NumObservations() const;
//     // Models consistent with the sampled observations (a minimal solver may give several).
//     void Estimate(std::span<const int> sample, std::vector<Model>* models) const;
//     // Squared residual of one observation under a model, in the estimator's units
//     // (normalised image units for the two-view models, so thresholds are px / focal).
//     double SquaredResidual(const Model& model, int observation) const;
//     // Optional: non-minimal refinement of a model on its inliers; false leaves it unchanged.
//     bool Refine(std::span<const int> inliers, Model* model) const;
//   };
#pragma once

#include <concepts>
#include <span>
#include <vector>

namespace marrt {

template <typename E>
concept RobustEstimator = requires(const E& e, std::span<const int> sample, std::vector<typename E::Model>* models,
                                   const typename E::Model& model, int observation) {
  { E::kMinSampleSize } -> std::convertible_to<int>;
  { e.NumObservations() } -> std::convertible_to<int>;
  e.Estimate(sample, models);
  { e.SquaredResidual(model, observation) } -> std::convertible_to<double>;
};

template <typename E>
concept RefinableEstimator = RobustEstimator<E> &&
    requires(const E& e, std::span<const int> inliers, typename E::Model* model) {
  { e.Refine(inliers, model) } -> std::convertible_to<bool>;
};

}  // namespace marrt
