// Hypotheses Evaluator, HypE (thesis 4.4.5, costs of table 5.2, complexity 5.4.5): turns the
// squared residual of an observation under a hypothesis into a cost, lower is better, and sums
// them into a hypothesis' score. Three costs, picked by options:
//   kInlierCount  inlier/outlier model (RANSAC): 0 for an inlier, 1 for an outlier, so the sum
//                 counts outliers among the tested observations;
//   kMsac         truncated quadratic (Torr and Zisserman 2000): min(r², t²);
//   kCauchy       Cauchy negative log-likelihood with scale t: log(1 + r²/t²), capped at a
//                 residual of 1000·t so a wild residual cannot swamp a hypothesis' score.
// t is the inlier threshold on the residual (not squared) in the estimator's units. A residual
// that is not finite (a degenerate observation under a model) is an outlier at the cost cap.
//
// Complexity: O(1) per test; a hypothesis on N observations costs O(N) (k_HypE per test).
#pragma once

#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

#include "absl/status/status.h"
#include "server/core/understand/estimator.h"

namespace marrt {

enum class CostFunction { kInlierCount, kMsac, kCauchy };

const char* CostFunctionName(CostFunction cost);

struct HypothesisEvaluatorOptions {
  CostFunction cost = CostFunction::kMsac;
  // Inlier threshold on the residual, in the estimator's units (normalised image units for the
  // two-view models: pixels / focal length).
  double inlier_threshold = 1.0;

  absl::Status Check() const;
};

class HypothesisEvaluator {
 public:
  // The options must pass Check() (a broken invariant otherwise).
  explicit HypothesisEvaluator(const HypothesisEvaluatorOptions& options);

  bool IsInlier(double squared_residual) const { return squared_residual <= squared_threshold_; }

  double Cost(double squared_residual) const {
    // NaN fails every comparison, so it lands on the outlier branch of each cost.
    switch (options_.cost) {
      case CostFunction::kInlierCount: return squared_residual <= squared_threshold_ ? 0.0 : 1.0;
      case CostFunction::kMsac: return squared_residual <= squared_threshold_ ? squared_residual : squared_threshold_;
      case CostFunction::kCauchy:
        return squared_residual <= cauchy_cap_ ? std::log1p(squared_residual / squared_threshold_) : cauchy_cap_cost_;
    }
    return outlier_cost_;
  }

  // The cost of an observation no hypothesis explains (the cap of the cost).
  double OutlierCost() const { return outlier_cost_; }
  const HypothesisEvaluatorOptions& options() const { return options_; }

 private:
  HypothesisEvaluatorOptions options_;
  double squared_threshold_;
  double cauchy_cap_;  // squared residual at which the Cauchy cost stops growing
  double cauchy_cap_cost_;
  double outlier_cost_;
};

struct HypothesisScore {
  double cost = 0.0;
  int num_inliers = 0;
};

// Score of `model` on every observation; its inliers in `inliers` (cleared first) when not null.
// Adds the N tests to `tests`.
template <RobustEstimator E>
HypothesisScore ScoreOnAllObservations(const E& estimator, const typename E::Model& model,
                                       const HypothesisEvaluator& evaluator, std::vector<int>* inliers,
                                       int64_t* tests) {
  if (inliers != nullptr) inliers->clear();
  HypothesisScore score;
  const int n = estimator.NumObservations();
  for (int j = 0; j < n; ++j) {
    const double r2 = estimator.SquaredResidual(model, j);
    score.cost += evaluator.Cost(r2);
    if (evaluator.IsInlier(r2)) {
      ++score.num_inliers;
      if (inliers != nullptr) inliers->push_back(j);
    }
  }
  *tests += n;
  return score;
}

}  // namespace marrt
