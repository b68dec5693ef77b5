// The last stage every robust scheme shares (thesis 4.4.5 → 4.4.6): the winner hypothesis is
// scored on all N observations for its inliers, refined on them when the estimator can
// (RefinableEstimator) and the options ask, and the run is judged a success when it explains
// at least min_inliers observations. A refined model replaces the winner only when its cost on
// all observations is not worse, so refinement can never lose a good hypothesis. Refinement is
// iterated (re-select the inliers, refine again) up to options.refine_iterations times while the
// cost falls: a winner chosen on partial scores by a preemptive scheme starts from a minimal
// sample's noise, and one pass on its first inlier set does not undo it.
//
// Complexity: O(N) residuals per scoring (at most two), plus the estimator's refinement.
#pragma once

#include <algorithm>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "server/core/understand/estimator.h"
#include "server/core/understand/hypothesis_evaluator.h"
#include "server/core/understand/robust_options.h"
#include "server/core/understand/robust_report.h"
#include "server/core/util/timing.h"

namespace marrt {

template <RobustEstimator E>
void FinalizeWinner(const E& estimator, const RobustOptions& options, const HypothesisEvaluator& evaluator,
                    typename E::Model winner, RobustReport<typename E::Model>* report) {
  const Stopwatch watch;
  std::vector<int> inliers;
  double cost = ScoreOnAllObservations(estimator, winner, evaluator, &inliers, &report->final_tests).cost;
  if constexpr (RefinableEstimator<E>) {
    for (int pass = 0;
         options.refine && pass < options.refine_iterations && static_cast<int>(inliers.size()) >= E::kMinSampleSize;
         ++pass) {
      typename E::Model refined = winner;
      if (!estimator.Refine(std::span<const int>(inliers), &refined)) break;
      std::vector<int> refined_inliers;
      const double refined_cost =
          ScoreOnAllObservations(estimator, refined, evaluator, &refined_inliers, &report->final_tests).cost;
      if (!(refined_cost <= cost)) break;
      const bool same_inliers = refined_inliers == inliers;
      winner = std::move(refined);
      inliers = std::move(refined_inliers);
      cost = refined_cost;
      report->refined = true;
      if (same_inliers) break;  // converged: refining again would fit the same set
    }
  }
  const int needed = std::max(options.min_inliers, E::kMinSampleSize);
  report->model = std::move(winner);
  report->inliers = std::move(inliers);
  report->cost = cost;
  report->success = static_cast<int>(report->inliers.size()) >= needed;
  report->reason = report->success ? std::string()
                                   : absl::StrCat("the best hypothesis explains ", report->inliers.size(),
                                                  " observations, fewer than the ", needed, " needed");
  report->refinement_seconds = watch.ElapsedSeconds();
}

}  // namespace marrt
