// The preemption schedule of Preemptive RANSAC (thesis 5.4.5 and appendix D): how many
// observations each step scores (the block B_i) and how many hypotheses survive to score them.
// Nistér's preemption function f(i) = ⌊M·2^(−⌊i/B⌋)⌋ halves the hypotheses after every block of
// B observations; BRUMA (Block Resizing for Under-Manned Amount of Assays Avoidance) generalises
// it to f = ⌊M·p^(step)⌋ with a rejection factor p and a block size B_i per step, so the blocks
// can be resized to cover all N observations (tables D.2, D.3). p = 0.5 is Nistér's halving; the
// thesis' p is the factor the survivors are multiplied by, so a smaller p rejects more.
//
// This is the pure accounting, no estimation: it reproduces tables D.1–D.3 exactly and is the
// plan the live scheme (preemptive_ransac.h) executes. Semantics, read off the tables:
//   step s = 1, 2, ... scores H_s = ⌊M·p^(s−1)⌋ hypotheses ("Remaining hypotheses") on the next
//   B_s observations ("Block size"), min(B_s, observations left) when they run short, so the
//   row's tests are B_s·H_s ("Total amount of tests");
//   the run ends when H_s < 1 (the hypotheses ran out, leaving "Untested observations") or when
//   every observation has been consumed (D.1, N = 500: 5 steps, 31 hypotheses left, the winner
//   is the best of those).
// Block schedules: kFixed (one B, Nistér suggests 100: D.1, D.2); kPerStep (an explicit list
// B_1..B_k, the last repeating while hypotheses and observations remain: D.3); kCoverAll (B
// derived so the steps that have hypotheses cover all N: ⌊N/K⌋ for K steps, the last step
// taking the rest, as D.3's last row does); kBreadthFirst (one block of all N observations, every
// hypothesis scored on every observation — what the thesis calls the depth-first setting of
// BRUMA, B_1 = N).
//
// Complexity: O(steps) = O(min(N, log M / log(1/p))); the schedule it describes costs
// Σ_s B_s·H_s tests (≈ 2·M·B for Nistér's function).
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace marrt {

struct PreemptionOptions {
  enum class BlockSchedule { kFixed, kPerStep, kCoverAll, kBreadthFirst };

  BlockSchedule schedule = BlockSchedule::kFixed;
  // kFixed: observations per step (Nistér's suggestion).
  int block_size = 100;
  // kPerStep: B_1, B_2, ...; the last one repeats.
  std::vector<int> blocks;
  // p: the hypotheses scored in step s are ⌊M·p^(s−1)⌋; in (0, 1). 0.5 is Nistér's halving.
  double rejection_factor = 0.5;

  absl::Status Check() const;
};

// Preemption options for the named schemes.
PreemptionOptions NisterPreemption(int block_size = 100);
// BRUMA with explicit blocks B_1..B_k (the last repeats); one block is a resized fixed block.
PreemptionOptions BrumaPreemption(std::vector<int> blocks, double rejection_factor = 0.5);
// BRUMA with blocks derived to cover all N observations.
PreemptionOptions BrumaCoverAllPreemption(double rejection_factor = 0.5);
// Every hypothesis on every observation, one step.
PreemptionOptions BreadthFirstPreemption();

const char* BlockScheduleName(PreemptionOptions::BlockSchedule schedule);

// One row of tables D.1–D.3.
struct PreemptionStep {
  int step = 0;                   // 1-based
  int block_size = 0;             // observations scored in this step
  int consumed_observations = 0;  // observations scored so far, this step's included
  int hypotheses = 0;             // hypotheses scored in this step ("Remaining hypotheses")
  int64_t tests = 0;              // block_size · hypotheses

  bool operator==(const PreemptionStep&) const = default;
};

struct PreemptionSchedule {
  enum class End { kHypothesesExhausted, kObservationsExhausted };

  int num_observations = 0;  // N
  int num_hypotheses = 0;    // M
  PreemptionOptions options;
  std::vector<PreemptionStep> steps;
  int consumed_observations = 0;
  int untested_observations = 0;  // N − consumed
  int64_t total_tests = 0;        // "Sum of tests"
  int hypotheses_left = 0;        // scored in the last step: the candidates for the winner
  End end = End::kHypothesesExhausted;
};

// H_s = ⌊M·p^(s−1)⌋ for step s >= 1 (a relative 1e-12 guards the floor against rounding).
int PreemptionHypotheses(int num_hypotheses, double rejection_factor, int step);

// The schedule for N observations and M hypotheses; N >= 1, M >= 1 and valid options.
absl::StatusOr<PreemptionSchedule> ComputePreemptionSchedule(int num_observations, int num_hypotheses,
                                                             const PreemptionOptions& options);

// "fixed block 100", "blocks 64, 70, 72", "blocks derived to cover N: 222 x 8, 224", ...
std::string DescribeBlocks(const PreemptionSchedule& schedule);

}  // namespace marrt
