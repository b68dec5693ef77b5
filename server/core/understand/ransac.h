// Depth-first RANSAC with adaptive stopping (Fischler and Bolles 1981; the baseline of thesis
// appendix D, "depth-first": each hypothesis is tested against all the observations before the
// next one is generated). The number of samples adapts to the best inlier ratio w found so far:
// k = log(1 − confidence) / log(1 − w^s) for samples of s observations, within [min_iterations,
// max_iterations]. The winner is the hypothesis of lowest cost (HypothesisEvaluator), then
// scored for its inliers and refined (robust_winner.h). Written once over RobustEstimator and
// sharing the Sampler, the Hypotheses Generator and the evaluator with Preemptive RANSAC.
//
// Complexity: O(k·(t_solve + hypotheses per sample · N)) — every hypothesis costs N tests.
//
//   Ransac<MyEstimator> ransac(options);
//   absl::StatusOr<RobustReport<MyEstimator::Model>> report = ransac.Estimate(estimator);
#pragma once

#include <algorithm>
#include <cstdint>
#include <limits>
#include <optional>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "server/core/understand/estimator.h"
#include "server/core/understand/hypothesis_evaluator.h"
#include "server/core/understand/hypothesis_generator.h"
#include "server/core/understand/randomizer.h"
#include "server/core/understand/robust_options.h"
#include "server/core/understand/robust_report.h"
#include "server/core/understand/robust_winner.h"
#include "server/core/understand/sampler.h"
#include "server/core/util/timing.h"

namespace marrt {

struct RansacOptions {
  RobustOptions robust;
  // Samples drawn at most, and at least (the adaptive bound never goes below it).
  int max_iterations = 10000;
  int min_iterations = 0;
  // Probability that at least one all-inlier sample was drawn when the adaptive bound stops.
  double confidence = 0.999;

  absl::Status Check() const;
};

// Samples needed so that one of them holds only inliers with probability `confidence`, when a
// fraction num_inliers / num_observations of the observations are inliers; in [0, max_iterations].
int RansacRequiredIterations(int num_inliers, int num_observations, int sample_size, double confidence,
                             int max_iterations);

template <RobustEstimator E>
class Ransac {
 public:
  using Model = typename E::Model;
  using Report = RobustReport<Model>;

  explicit Ransac(const RansacOptions& options) : options_(options) {}

  // Bad options or input (fewer observations than the minimal sample, a sampler that does not
  // fit the estimator) give a Status; a run that finds no good model is a report with success
  // false and the reason. Without a sampler, samples are uniform.
  absl::StatusOr<Report> Estimate(const E& estimator, Sampler* sampler = nullptr) const {
    if (absl::Status s = options_.Check(); !s.ok()) return s;
    std::optional<UniformSampler> own_sampler;
    absl::StatusOr<Sampler*> resolved = ResolveSampler(estimator, sampler, &own_sampler);
    if (!resolved.ok()) return resolved.status();

    const Stopwatch total;
    const HypothesisEvaluator evaluator(options_.robust.evaluator);
    Randomizer rng(options_.robust.seed);
    HypothesisGenerator<E> generator(estimator, *resolved, &rng);
    const int n = estimator.NumObservations();

    Report report;
    std::vector<Model> hypotheses;
    std::optional<Model> best;
    HypothesisScore best_score{.cost = 0.0, .num_inliers = 0};
    int required = options_.max_iterations;
    double generation_seconds = 0.0, scoring_seconds = 0.0;
    int iteration = 0;
    for (; iteration < std::max(required, options_.min_iterations); ++iteration) {
      const Stopwatch generation;
      hypotheses.clear();
      generator.Generate(std::numeric_limits<int>::max(), &hypotheses);
      generation_seconds += generation.ElapsedSeconds();
      report.hypotheses_generated += static_cast<int>(hypotheses.size());

      const Stopwatch scoring;
      for (Model& hypothesis : hypotheses) {
        const HypothesisScore score = ScoreOnAllObservations(estimator, hypothesis, evaluator, nullptr, &report.tests);
        if (!best || score.cost < best_score.cost) {
          best = std::move(hypothesis);
          best_score = score;
          required = RansacRequiredIterations(best_score.num_inliers, n, E::kMinSampleSize, options_.confidence,
                                              options_.max_iterations);
        }
      }
      scoring_seconds += scoring.ElapsedSeconds();
    }
    report.steps = iteration;
    report.samples = generator.samples();
    report.degenerate_samples = generator.degenerate_samples();
    report.stop = iteration >= options_.max_iterations && required >= options_.max_iterations
                      ? RobustStop::kMaxIterations
                      : RobustStop::kConverged;
    report.generation_seconds = generation_seconds;
    report.scoring_seconds = scoring_seconds;
    if (!best) {
      report.stop = RobustStop::kNoHypothesis;
      report.reason = absl::StrCat("none of the ", report.samples, " samples gave a hypothesis (degenerate data)");
    } else {
      report.consumed_observations = n;
      report.hypotheses_left = 1;
      FinalizeWinner(estimator, options_.robust, evaluator, std::move(*best), &report);
    }
    report.random_draws = rng.draws();
    report.total_seconds = total.ElapsedSeconds();
    return report;
  }

  const RansacOptions& options() const { return options_; }

 private:
  RansacOptions options_;
};

}  // namespace marrt
