// The options every robust scheme of the Scene Understander shares (thesis 4.4.5): how
// hypotheses are scored, what makes a winner a success, whether it is refined, and the seed
// that makes a run reproducible. Each scheme embeds them as `robust` in its own options.
#pragma once

#include <cstdint>
#include "absl/strings/string_view.h"

#include "absl/status/status.h"
#include "server/core/understand/hypothesis_evaluator.h"

namespace marrt {

struct RobustOptions {
  HypothesisEvaluatorOptions evaluator;
  // Inliers a winner needs for success; 0: the estimator's minimal sample size.
  int min_inliers = 0;
  // Refine the winner on its inliers when the estimator has Refine (RefinableEstimator); the
  // refined model is kept only when its cost on all observations is not worse.
  bool refine = true;
  // Refine, re-select the inliers and refine again, at most this many times (>= 1).
  int refine_iterations = 3;
  uint64_t seed = 0;

  absl::Status Check() const;
};

}  // namespace marrt
