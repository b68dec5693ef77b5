// One session's choice of robust scheme and sampler (thesis 4.4.2–4.4.5), and the single place
// that turns it into a run of the right scheme over any estimator: depth-first RANSAC (the
// baseline), Preemptive RANSAC with Nistér's preemption function, BRUMA (a block schedule, or
// blocks derived to cover all N observations), breadth-first, or a time budget; uniform or
// VALEN sampling. The two-view initialiser and the PnP tracker both call EstimateRobustly, so
// the open message's estimator options reach every estimate of the session.
#pragma once

#include <optional>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "server/core/understand/preemptive_ransac.h"
#include "server/core/understand/ransac.h"
#include "server/core/understand/valen_sampler.h"

namespace marrt {

enum class RobustScheme { kRansac, kPreemptiveNister, kBruma, kBreadthFirst, kTimeBudget };
enum class SamplerChoice { kUniform, kValen };

const char* RobustSchemeName(RobustScheme scheme);

struct RobustEstimationOptions {
  RobustScheme scheme = RobustScheme::kBruma;
  SamplerChoice sampler = SamplerChoice::kUniform;
  // Preemptive schemes: the fixed number of hypotheses M.
  int hypotheses = 500;
  // Nistér's fixed block size B.
  int block_size = 100;
  // BRUMA's block schedule B_1, B_2, ...; empty: blocks derived to cover all N observations.
  std::vector<int> blocks;
  // BRUMA's rejection factor p (the fraction of hypotheses kept per step; 0.5 halves them).
  double rejection_factor = 0.5;
  // kTimeBudget: hypotheses are generated and scored within this budget.
  double time_budget_ms = 5.0;
  // Depth-first RANSAC: at most this many samples, adaptive stop at this confidence.
  int max_iterations = 1000;
  double confidence = 0.999;
  CostFunction cost = CostFunction::kMsac;
  ValenOptions valen;
  uint64_t seed = 1;
  absl::Status Check() const;
};

template <RobustEstimator E>
absl::StatusOr<RobustReport<typename E::Model>> EstimateRobustly(const E& estimator,
                                                                 const RobustEstimationOptions& options,
                                                                 double inlier_threshold,
                                                                 std::span<const Eigen::Vector2d> positions_px,
                                                                 int image_width, int image_height) {
  if (absl::Status st = options.Check(); !st.ok()) return st;
  RobustOptions robust;
  robust.evaluator.cost = options.cost;
  robust.evaluator.inlier_threshold = inlier_threshold;
  robust.seed = options.seed;
  std::optional<ValenSampler> valen;
  if (options.sampler == SamplerChoice::kValen) {
    absl::StatusOr<ValenSampler> created =
        ValenSampler::Create(options.valen, positions_px, image_width, image_height, E::kMinSampleSize);
    if (!created.ok()) return created.status();
    valen.emplace(std::move(*created));
  }
  Sampler* sampler = valen ? &*valen : nullptr;
  if (options.scheme == RobustScheme::kRansac) {
    RansacOptions ransac;
    ransac.robust = robust;
    ransac.max_iterations = options.max_iterations;
    ransac.confidence = options.confidence;
    return Ransac<E>(ransac).Estimate(estimator, sampler);
  }
  PreemptiveRansacOptions preemptive;
  preemptive.robust = robust;
  preemptive.num_hypotheses = options.hypotheses;
  switch (options.scheme) {
    case RobustScheme::kPreemptiveNister: preemptive.preemption = NisterPreemption(options.block_size); break;
    case RobustScheme::kBreadthFirst: preemptive.preemption = BreadthFirstPreemption(); break;
    case RobustScheme::kTimeBudget:
      preemptive.preemption = BrumaCoverAllPreemption(options.rejection_factor);
      preemptive.time_budget_s = options.time_budget_ms / 1000.0;
      break;
    default:
      preemptive.preemption = options.blocks.empty() ? BrumaCoverAllPreemption(options.rejection_factor)
                                                     : BrumaPreemption(options.blocks, options.rejection_factor);
      break;
  }
  return PreemptiveRansac<E>(preemptive).Estimate(estimator, sampler);
}

}  // namespace marrt
