#include "server/core/understand/robust_estimation.h"

#include "absl/strings/str_cat.h"
#include "server/core/util/field_error.h"

namespace marrt {

const char* RobustSchemeName(RobustScheme scheme) {
  switch (scheme) {
    case RobustScheme::kRansac: return "RANSAC";
    case RobustScheme::kPreemptiveNister: return "PREEMPTIVE_NISTER";
    case RobustScheme::kBruma: return "BRUMA";
    case RobustScheme::kBreadthFirst: return "BREADTH_FIRST";
    case RobustScheme::kTimeBudget: return "TIME_BUDGET";
  }
  return "UNKNOWN";
}

absl::Status RobustEstimationOptions::Check() const {
  if (hypotheses < 1 || hypotheses > 100000) return InvalidField("estimator.hypotheses", "must lie in [1, 100000]");
  if (block_size < 1) return InvalidField("estimator.block_size", "must be at least 1");
  for (size_t i = 0; i < blocks.size(); ++i) {
    if (blocks[i] < 1) return InvalidField(absl::StrCat("estimator.block_sizes[", i, "]"), "must be at least 1");
  }
  if (!(rejection_factor > 0.0 && rejection_factor < 1.0)) {
    return InvalidField("estimator.rejection_factor", "must lie in (0, 1)");
  }
  if (!(time_budget_ms > 0.0 && time_budget_ms < 10000.0)) {
    return InvalidField("estimator.time_budget_ms", "must lie in (0, 10000)");
  }
  if (max_iterations < 1) return InvalidField("estimator.max_iterations", "must be at least 1");
  if (!(confidence > 0.0 && confidence < 1.0)) return InvalidField("estimator.confidence", "must lie in (0, 1)");
  return PrefixField(valen.Check(), "estimator.valen");
}

}  // namespace marrt
