#include "server/core/understand/preemption_schedule.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "server/core/util/field_error.h"

namespace marrt {
namespace {

// Steps with at least one hypothesis to score, counting no further than `limit`.
int StepsWithHypotheses(int num_hypotheses, double p, int limit) {
  int steps = 0;
  while (steps < limit && PreemptionHypotheses(num_hypotheses, p, steps + 1) >= 1) ++steps;
  return steps;
}

}  // namespace

absl::Status PreemptionOptions::Check() const {
  if (!(rejection_factor > 0.0 && rejection_factor < 1.0)) {
    return InvalidField("rejection_factor", absl::StrCat("must be in (0, 1), got ", rejection_factor));
  }
  switch (schedule) {
    case BlockSchedule::kFixed:
      if (block_size < 1) return InvalidField("block_size", absl::StrCat("must be >= 1, got ", block_size));
      return absl::OkStatus();
    case BlockSchedule::kPerStep:
      if (blocks.empty()) return InvalidField("blocks", "a per-step schedule needs at least one block size");
      for (size_t i = 0; i < blocks.size(); ++i) {
        if (blocks[i] < 1)
          return InvalidField(absl::StrCat("blocks[", i, "]"), absl::StrCat("must be >= 1, got ", blocks[i]));
      }
      return absl::OkStatus();
    case BlockSchedule::kCoverAll:
    case BlockSchedule::kBreadthFirst: return absl::OkStatus();
  }
  return InvalidField("schedule", absl::StrCat("unknown block schedule ", static_cast<int>(schedule)));
}

PreemptionOptions NisterPreemption(int block_size) {
  PreemptionOptions options;
  options.schedule = PreemptionOptions::BlockSchedule::kFixed;
  options.block_size = block_size;
  options.rejection_factor = 0.5;
  return options;
}

PreemptionOptions BrumaPreemption(std::vector<int> blocks, double rejection_factor) {
  PreemptionOptions options;
  options.schedule = PreemptionOptions::BlockSchedule::kPerStep;
  options.blocks = std::move(blocks);
  options.rejection_factor = rejection_factor;
  return options;
}

PreemptionOptions BrumaCoverAllPreemption(double rejection_factor) {
  PreemptionOptions options;
  options.schedule = PreemptionOptions::BlockSchedule::kCoverAll;
  options.rejection_factor = rejection_factor;
  return options;
}

PreemptionOptions BreadthFirstPreemption() {
  PreemptionOptions options;
  options.schedule = PreemptionOptions::BlockSchedule::kBreadthFirst;
  return options;
}

const char* BlockScheduleName(PreemptionOptions::BlockSchedule schedule) {
  switch (schedule) {
    case PreemptionOptions::BlockSchedule::kFixed: return "fixed";
    case PreemptionOptions::BlockSchedule::kPerStep: return "per-step";
    case PreemptionOptions::BlockSchedule::kCoverAll: return "cover-all";
    case PreemptionOptions::BlockSchedule::kBreadthFirst: return "breadth-first";
  }
  return "unknown";
}

int PreemptionHypotheses(int num_hypotheses, double rejection_factor, int step) {
  if (step <= 1) return num_hypotheses;
  const double h = std::floor(num_hypotheses * std::pow(rejection_factor, step - 1) * (1.0 + 1e-12));
  return static_cast<int>(std::min<double>(h, num_hypotheses));
}

absl::StatusOr<PreemptionSchedule> ComputePreemptionSchedule(int num_observations, int num_hypotheses,
                                                             const PreemptionOptions& options) {
  if (absl::Status s = options.Check(); !s.ok()) return s;
  if (num_observations < 1)
    return InvalidField("num_observations", absl::StrCat("must be >= 1, got ", num_observations));
  if (num_hypotheses < 1) return InvalidField("num_hypotheses", absl::StrCat("must be >= 1, got ", num_hypotheses));

  PreemptionSchedule schedule;
  schedule.num_observations = num_observations;
  schedule.num_hypotheses = num_hypotheses;
  schedule.options = options;
  const double p = options.rejection_factor;

  // kCoverAll: K steps have hypotheses; every step but the last takes ⌊N/K⌋, the last the rest.
  int cover_steps = 0, cover_block = 0;
  if (options.schedule == PreemptionOptions::BlockSchedule::kCoverAll) {
    cover_steps = StepsWithHypotheses(num_hypotheses, p, num_observations);
    cover_block = std::max(1, num_observations / cover_steps);
  }
  auto block_for_step = [&](int step, int consumed) -> int {
    switch (options.schedule) {
      case PreemptionOptions::BlockSchedule::kFixed: return options.block_size;
      case PreemptionOptions::BlockSchedule::kPerStep:
        return options.blocks[std::min<size_t>(step - 1, options.blocks.size() - 1)];
      case PreemptionOptions::BlockSchedule::kCoverAll:
        return step < cover_steps ? cover_block : num_observations - consumed;
      case PreemptionOptions::BlockSchedule::kBreadthFirst: return num_observations;
    }
    return num_observations;
  };

  int consumed = 0;
  for (int step = 1; consumed < num_observations; ++step) {
    const int hypotheses = PreemptionHypotheses(num_hypotheses, p, step);
    if (hypotheses < 1) break;
    const int block = std::min(block_for_step(step, consumed), num_observations - consumed);
    consumed += block;
    const int64_t tests = static_cast<int64_t>(block) * hypotheses;
    schedule.steps.push_back({step, block, consumed, hypotheses, tests});
    schedule.total_tests += tests;
  }
  schedule.consumed_observations = consumed;
  schedule.untested_observations = num_observations - consumed;
  schedule.hypotheses_left = schedule.steps.back().hypotheses;  // step 1 always scores M >= 1
  schedule.end = consumed == num_observations ? PreemptionSchedule::End::kObservationsExhausted
                                              : PreemptionSchedule::End::kHypothesesExhausted;
  return schedule;
}

std::string DescribeBlocks(const PreemptionSchedule& schedule) {
  const PreemptionOptions& o = schedule.options;
  switch (o.schedule) {
    case PreemptionOptions::BlockSchedule::kFixed: return absl::StrCat("fixed block ", o.block_size);
    case PreemptionOptions::BlockSchedule::kPerStep:
      return absl::StrCat("blocks ", absl::StrJoin(o.blocks, ", "), o.blocks.size() > 1 ? " (last repeats)" : "");
    case PreemptionOptions::BlockSchedule::kCoverAll: {
      const auto& steps = schedule.steps;
      const int first = steps.front().block_size;
      int same = 0;
      while (same < static_cast<int>(steps.size()) && steps[same].block_size == first) ++same;
      std::string text = absl::StrCat("blocks derived to cover N: ", first, " x ", same);
      for (size_t i = same; i < steps.size(); ++i) absl::StrAppend(&text, ", ", steps[i].block_size);
      return text;
    }
    case PreemptionOptions::BlockSchedule::kBreadthFirst: return "breadth-first: one block of all N";
  }
  return "unknown";
}

}  // namespace marrt
