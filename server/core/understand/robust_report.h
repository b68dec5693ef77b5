// What a robust estimation run reports (in the manner of Ceres' Solver::Summary and COLMAP's
// RANSAC::Report): the winner and its inliers, why the run stopped, and exact accounting of the
// work — samples, hypotheses, preemption steps, hypothesis × observation tests, consumed and
// untested observations, hypotheses left, time per stage. The accounting of a preemptive run
// row by row equals ComputePreemptionSchedule() for the hypotheses it generated (tables D.1–D.3),
// so the thesis' time-complexity analysis (5.4.5) can be checked against real runs.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "server/core/understand/preemption_schedule.h"

namespace marrt {

enum class RobustStop {
  kConverged,              // RANSAC: the adaptive bound on iterations was reached
  kMaxIterations,          // RANSAC: max_iterations ran out first
  kHypothesesExhausted,    // preemption left no hypothesis for the next step
  kObservationsExhausted,  // every observation was scored
  kTimeBudget,             // the time budget ran out
  kNoHypothesis,           // no sample gave a hypothesis (degenerate data)
};

const char* RobustStopName(RobustStop stop);

template <typename Model>
struct RobustReport {
  bool success = false;  // a winner with at least min_inliers inliers
  std::string reason;    // why it failed; empty on success
  RobustStop stop = RobustStop::kNoHypothesis;

  Model model{};             // the winner (refined when `refined`); meaningful only on success
  std::vector<int> inliers;  // indices of the observations the winner explains, ascending
  // The evaluator's cost of the winner on all N observations (lower is better).
  double cost = std::numeric_limits<double>::infinity();
  bool refined = false;  // Refine() improved the winner and the result was kept

  // Hypotheses generation (Sampler + HyGe).
  int64_t samples = 0;             // minimal samples drawn
  int64_t degenerate_samples = 0;  // samples the solver gave no model for
  int hypotheses_generated = 0;
  int64_t random_draws = 0;  // Randomizer outputs: samples and the observation shuffle

  // Scoring (HypE). Preemptive schemes: `step_log` is the executed schedule, one row per step
  // (block, consumed observations, hypotheses scored in the step, its tests). RANSAC: one step
  // per sample, no log.
  int steps = 0;
  std::vector<PreemptionStep> step_log;
  int64_t tests = 0;        // hypothesis × observation tests made to choose the winner
  int64_t final_tests = 0;  // residuals of the winner afterwards: inliers, refinement check
  int consumed_observations = 0;
  int untested_observations = 0;
  int hypotheses_left = 0;  // candidates the winner was chosen among

  // Wall time, seconds.
  double generation_seconds = 0.0;
  double scoring_seconds = 0.0;
  double refinement_seconds = 0.0;  // the winner's inliers and its refinement
  double total_seconds = 0.0;
};

}  // namespace marrt
