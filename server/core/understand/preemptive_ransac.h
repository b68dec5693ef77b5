// Preemptive RANSAC (Nistér 2003, 2005; thesis 5.4.5 and appendix D) with Nistér's preemption
// function f(i) = ⌊M·2^(−⌊i/B⌋)⌋ or BRUMA's ⌊M·p^(step)⌋ with resized blocks B_i, plus the
// breadth-first scheme (one block of all N) and a time-budget mode — one template over
// RobustEstimator for every model, sharing Sampler, HyGe and HypE with depth-first RANSAC.
//
// A run: (1) the observations are shuffled once (seeded); (2) a fixed number M of hypotheses is
// generated up front (the real-time constraint fixes M, not the data); (3) step s scores the
// hypotheses still alive on the next block B_s of observations, accumulating their costs, and
// the best ⌊M·p^s⌋ survive into step s + 1 (ties broken by generation order, so a seed fixes the
// result); (4) when the hypotheses or the observations run out, the lowest-cost survivor wins
// and is scored on all N observations for its inliers and refined (robust_winner.h). Steps (3)
// follow ComputePreemptionSchedule() for the M hypotheses actually generated, and the report's
// step log and tests are counted as they are made, so they equal tables D.1–D.3 exactly.
//
// Time-budget mode (time_budget_s > 0): generation stops at M hypotheses or when the budget is
// spent (with at least one hypothesis), and no step after the first starts once it is spent;
// the winner is the best of the hypotheses alive then (stop = kTimeBudget).
//
// Complexity: t_HypE = k_HypE·Σ_i B_i·H_i tests (≈ 2·M·B for Nistér's function) plus M minimal
// solves and O(N) for the winner; memory O(M + N).
//
//   PreemptiveRansacOptions options;
//   options.robust.evaluator.inlier_threshold = 1.0 / focal_px;
//   options.num_hypotheses = 500;
//   options.preemption = BrumaPreemption({64, 70, 72, 80, 96, 192, 320, 1106});  // table D.3
//   PreemptiveRansac<MyEstimator> scheme(options);
//   absl::StatusOr<RobustReport<MyEstimator::Model>> report = scheme.Estimate(estimator);
#pragma once

#include <algorithm>
#include <cstdint>
#include <numeric>
#include <optional>
#include <span>
#include <utility>
#include <vector>

#include <glog/logging.h>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "server/core/understand/estimator.h"
#include "server/core/understand/hypothesis_evaluator.h"
#include "server/core/understand/hypothesis_generator.h"
#include "server/core/understand/preemption_schedule.h"
#include "server/core/understand/randomizer.h"
#include "server/core/understand/robust_options.h"
#include "server/core/understand/robust_report.h"
#include "server/core/understand/robust_winner.h"
#include "server/core/understand/sampler.h"
#include "server/core/util/timing.h"

namespace marrt {

struct PreemptiveRansacOptions {
  RobustOptions robust;
  // Nistér's function with B = 100 by default; see the factories below for BRUMA.
  PreemptionOptions preemption;
  // M: hypotheses generated before scoring starts.
  int num_hypotheses = 500;
  // Generation gives up after M times this many samples (degenerate data gives no models).
  int max_samples_per_hypothesis = 10;
  // Seconds for the whole run; 0 means none (see the time-budget mode above).
  double time_budget_s = 0.0;

  absl::Status Check() const;
};

// Keeps in `alive` the `keep` hypotheses of lowest cost (ties: lowest index), in no order.
void KeepLowestCost(int keep, std::span<const double> cost, std::vector<int>* alive);

template <RobustEstimator E>
class PreemptiveRansac {
 public:
  using Model = typename E::Model;
  using Report = RobustReport<Model>;

  explicit PreemptiveRansac(const PreemptiveRansacOptions& options) : options_(options) {}

  // Bad options or input (fewer observations than the minimal sample, a sampler that does not
  // fit the estimator) give a Status; a run that finds no good model is a report with success
  // false and the reason. Without a sampler, samples are uniform.
  absl::StatusOr<Report> Estimate(const E& estimator, Sampler* sampler = nullptr) const {
    if (absl::Status s = options_.Check(); !s.ok()) return s;
    std::optional<UniformSampler> own_sampler;
    absl::StatusOr<Sampler*> resolved = ResolveSampler(estimator, sampler, &own_sampler);
    if (!resolved.ok()) return resolved.status();

    const Stopwatch total;
    const double budget = options_.time_budget_s;
    auto budget_spent = [&] { return budget > 0.0 && total.ElapsedSeconds() >= budget; };
    const HypothesisEvaluator evaluator(options_.robust.evaluator);
    Randomizer rng(options_.robust.seed);
    const int n = estimator.NumObservations();
    Report report;
    bool cut_by_budget = false;

    // (1) One seeded shuffle: every block is a random subset of the observations.
    std::vector<int> order(n);
    std::iota(order.begin(), order.end(), 0);
    rng.Shuffle(order);

    // (2) M hypotheses up front.
    const Stopwatch generation;
    const int m = options_.num_hypotheses;
    const int64_t max_samples = static_cast<int64_t>(m) * options_.max_samples_per_hypothesis;
    std::vector<Model> hypotheses;
    hypotheses.reserve(m);
    HypothesisGenerator<E> generator(estimator, *resolved, &rng);
    while (static_cast<int>(hypotheses.size()) < m && generator.samples() < max_samples) {
      if (!hypotheses.empty() && budget_spent()) {
        cut_by_budget = true;
        break;
      }
      generator.Generate(m - static_cast<int>(hypotheses.size()), &hypotheses);
    }
    report.samples = generator.samples();
    report.degenerate_samples = generator.degenerate_samples();
    report.hypotheses_generated = static_cast<int>(hypotheses.size());
    report.generation_seconds = generation.ElapsedSeconds();
    if (hypotheses.empty()) {
      report.stop = RobustStop::kNoHypothesis;
      report.reason = absl::StrCat("none of the ", report.samples, " samples gave a hypothesis (degenerate data)");
      report.untested_observations = n;
      report.random_draws = rng.draws();
      report.total_seconds = total.ElapsedSeconds();
      return report;
    }

    // (3) Block by block, keeping the best after each step.
    const Stopwatch scoring;
    absl::StatusOr<PreemptionSchedule> plan =
        ComputePreemptionSchedule(n, report.hypotheses_generated, options_.preemption);
    CHECK(plan.ok()) << plan.status();  // options and n, M >= 1 were checked above
    std::vector<double> cost(hypotheses.size(), 0.0);
    std::vector<int> alive(hypotheses.size());
    std::iota(alive.begin(), alive.end(), 0);
    int consumed = 0;
    for (const PreemptionStep& planned : plan->steps) {
      if (planned.step > 1 && budget_spent()) {
        cut_by_budget = true;
        break;
      }
      if (planned.hypotheses < static_cast<int>(alive.size())) KeepLowestCost(planned.hypotheses, cost, &alive);
      const std::span<const int> block(order.data() + consumed, planned.block_size);
      int64_t step_tests = 0;
      for (const int h : alive) {
        const Model& model = hypotheses[h];
        double c = 0.0;
        for (const int j : block) {
          c += evaluator.Cost(estimator.SquaredResidual(model, j));
          ++step_tests;
        }
        cost[h] += c;
      }
      consumed += static_cast<int>(block.size());
      report.step_log.push_back(
          {planned.step, static_cast<int>(block.size()), consumed, static_cast<int>(alive.size()), step_tests});
      report.tests += step_tests;
    }
    report.steps = static_cast<int>(report.step_log.size());
    report.consumed_observations = consumed;
    report.untested_observations = n - consumed;
    report.hypotheses_left = static_cast<int>(alive.size());
    report.stop = cut_by_budget                                                  ? RobustStop::kTimeBudget
                  : plan->end == PreemptionSchedule::End::kObservationsExhausted ? RobustStop::kObservationsExhausted
                                                                                 : RobustStop::kHypothesesExhausted;
    const int winner = *std::min_element(
        alive.begin(), alive.end(), [&](int a, int b) { return cost[a] < cost[b] || (cost[a] == cost[b] && a < b); });
    report.scoring_seconds = scoring.ElapsedSeconds();

    // (4) The winner on all observations, refined.
    FinalizeWinner(estimator, options_.robust, evaluator, std::move(hypotheses[winner]), &report);
    report.random_draws = rng.draws();
    report.total_seconds = total.ElapsedSeconds();
    return report;
  }

  const PreemptiveRansacOptions& options() const { return options_; }

 private:
  PreemptiveRansacOptions options_;
};

}  // namespace marrt
