#include "server/core/understand/preemptive_ransac.h"

#include <cmath>

#include "server/core/util/field_error.h"

namespace marrt {
namespace {
// Hypotheses are held in memory at once; beyond this a session config is a mistake.
constexpr int kMaxHypotheses = 1'000'000;
}  // namespace

absl::Status PreemptiveRansacOptions::Check() const {
  if (absl::Status s = robust.Check(); !s.ok()) return PrefixField(s, "robust");
  if (absl::Status s = preemption.Check(); !s.ok()) return PrefixField(s, "preemption");
  if (num_hypotheses < 1 || num_hypotheses > kMaxHypotheses) {
    return InvalidField("num_hypotheses", absl::StrCat("must be in [1, ", kMaxHypotheses, "], got ", num_hypotheses));
  }
  if (max_samples_per_hypothesis < 1) {
    return InvalidField("max_samples_per_hypothesis", absl::StrCat("must be >= 1, got ", max_samples_per_hypothesis));
  }
  if (!(time_budget_s >= 0.0) || !std::isfinite(time_budget_s)) {
    return InvalidField("time_budget_s", absl::StrCat("must be finite and >= 0, got ", time_budget_s));
  }
  return absl::OkStatus();
}

void KeepLowestCost(int keep, std::span<const double> cost, std::vector<int>* alive) {
  if (keep >= static_cast<int>(alive->size())) return;
  // (cost, index) is a total order, so the kept set does not depend on the library's nth_element.
  std::nth_element(alive->begin(), alive->begin() + keep, alive->end(),
                   [&](int a, int b) { return cost[a] < cost[b] || (cost[a] == cost[b] && a < b); });
  alive->resize(keep);
}

}  // namespace marrt
