// Sampler (thesis 4.4.2, complexity 5.4.2): draws the minimal samples the Hypotheses Generator
// turns into hypotheses, never one observation twice in a sample. Global samplers live here:
// uniform (every observation alike) and weighted (by a per-observation score, e.g. the match
// quality); VALEN's local samplers are in valen_sampler.h. Every sampler counts its samples and
// the Randomizer draws they cost, so a run's report can account for them.
//
// Complexity: t_Sampler = k_weight·s for s samples: O(sample size) per uniform sample, O(sample
// size · log N) per weighted sample (binary search on the cumulative weights).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "absl/status/statusor.h"
#include "server/core/understand/randomizer.h"

namespace marrt {

// One minimal sample: distinct observation indices, and which generator (minimal solver) is to
// turn it into hypotheses. Global samplers use generator 0; VALEN gives each node its own.
struct MinimalSample {
  std::vector<int> indices;
  int generator = 0;
  int node = -1;  // the Local Estimation Node it was drawn in; -1 for a global sampler
};

struct SamplerReport {
  int64_t samples = 0;
  int64_t draws = 0;  // Randomizer outputs these samples consumed
};

class Sampler {
 public:
  virtual ~Sampler() = default;

  // Fills `sample` (its buffers are reused) and counts it.
  void Draw(Randomizer* rng, MinimalSample* sample) {
    const int64_t before = rng->draws();
    DrawSample(rng, sample);
    ++report_.samples;
    report_.draws += rng->draws() - before;
  }

  // The smallest sample this sampler draws (VALEN nodes may use larger ones).
  virtual int MinSampleSize() const = 0;
  // Observations it draws from (the schemes check it matches the estimator).
  virtual int NumObservations() const = 0;

  const SamplerReport& report() const { return report_; }

 protected:
  virtual void DrawSample(Randomizer* rng, MinimalSample* sample) = 0;

 private:
  SamplerReport report_;
};

// Draws `size` distinct entries of `pool` into `out` (resized) by a partial Fisher–Yates shuffle
// of `pool` in place: a uniform subset whatever order earlier draws left the pool in, for exactly
// `size` UniformInt calls. size <= pool.size().
void DrawDistinct(Randomizer* rng, std::span<int> pool, int size, std::vector<int>* out);

// Every observation equally likely: a partial Fisher–Yates shuffle over a persistent index pool,
// so each sample costs exactly `sample_size` UniformInt calls and holds no repetition.
class UniformSampler final : public Sampler {
 public:
  static absl::StatusOr<UniformSampler> Create(int num_observations, int sample_size);

  int MinSampleSize() const override { return sample_size_; }
  int NumObservations() const override { return static_cast<int>(pool_.size()); }

 protected:
  void DrawSample(Randomizer* rng, MinimalSample* sample) override;

 private:
  UniformSampler(int num_observations, int sample_size);

  int sample_size_;
  std::vector<int> pool_;
};

// Observation i drawn with probability proportional to weights[i] among those not yet in the
// sample (successive sampling without replacement). Zero weights are never drawn. Weights must
// be finite and non-negative with at least `sample_size` of them positive.
class WeightedSampler final : public Sampler {
 public:
  static absl::StatusOr<WeightedSampler> Create(std::span<const double> weights, int sample_size);

  int MinSampleSize() const override { return sample_size_; }
  int NumObservations() const override { return static_cast<int>(weights_.size()); }

 protected:
  void DrawSample(Randomizer* rng, MinimalSample* sample) override;

 private:
  WeightedSampler(std::span<const double> weights, int sample_size);

  int DrawExcluding(Randomizer* rng, std::span<const int> chosen) const;

  int sample_size_;
  std::vector<double> weights_;
  std::vector<double> cumulative_;  // cumulative_[i] = weights_[0] + ... + weights_[i]
};

}  // namespace marrt
