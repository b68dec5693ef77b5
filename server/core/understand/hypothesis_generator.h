// Hypotheses Generator, HyGe (thesis 4.4.3, complexity 5.4.3): draws minimal samples from a
// Sampler and turns each into hypotheses with the estimator's minimal solver (which may give
// several, e.g. up to ten essential matrices from five points, or none for a degenerate sample).
// With VALEN each sample names the generator of its node; an estimator that offers
// Estimate(sample, generator, models) (MultiGeneratorEstimator) receives it and picks its solver,
// any other estimator ignores it. Shared by every scheme so they sample and generate alike.
//
// Complexity: t_HyGe = k_Scheme + k_HyGe·gr for gr generation rounds (samples).
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "server/core/understand/estimator.h"
#include "server/core/understand/randomizer.h"
#include "server/core/understand/sampler.h"
#include "server/core/util/field_error.h"

namespace marrt {

// An estimator with several minimal solvers, one per generator id (VALEN nodes may differ).
template <typename E>
concept MultiGeneratorEstimator = RobustEstimator<E> &&
    requires(const E& e, std::span<const int> sample, int generator, std::vector<typename E::Model>* models) {
  e.Estimate(sample, generator, models);
};

// The sampler a scheme uses: `given`, checked against the estimator, or a uniform sampler kept
// in `storage` when none is given.
template <RobustEstimator E>
absl::StatusOr<Sampler*> ResolveSampler(const E& estimator, Sampler* given, std::optional<UniformSampler>* storage) {
  const int n = estimator.NumObservations();
  const int s = E::kMinSampleSize;
  if (n < s) {
    return InvalidField("observations", absl::StrCat(n, " observations are fewer than the minimal sample of ", s));
  }
  if (given == nullptr) {
    absl::StatusOr<UniformSampler> uniform = UniformSampler::Create(n, s);
    if (!uniform.ok()) return uniform.status();
    storage->emplace(std::move(*uniform));
    return &**storage;
  }
  if (given->NumObservations() != n) {
    return InvalidField(
        "sampler", absl::StrCat("draws from ", given->NumObservations(), " observations but the estimator has ", n));
  }
  if (given->MinSampleSize() < s) {
    return InvalidField("sampler", absl::StrCat("draws samples of ", given->MinSampleSize(),
                                                " observations but the estimator needs ", s));
  }
  return given;
}

template <RobustEstimator E>
class HypothesisGenerator {
 public:
  using Model = typename E::Model;

  HypothesisGenerator(const E& estimator, Sampler* sampler, Randomizer* rng)
      : estimator_(estimator), sampler_(sampler), rng_(rng) {}

  // Draws one sample and appends the hypotheses its solver gives, at most `max_new` of them.
  // Returns how many were appended.
  int Generate(int max_new, std::vector<Model>* hypotheses) {
    sampler_->Draw(rng_, &sample_);
    ++samples_;
    models_.clear();
    if constexpr (MultiGeneratorEstimator<E>) {
      estimator_.Estimate(std::span<const int>(sample_.indices), sample_.generator, &models_);
    } else {
      estimator_.Estimate(std::span<const int>(sample_.indices), &models_);
    }
    if (models_.empty()) ++degenerate_samples_;
    const int n = std::min<int>(max_new, static_cast<int>(models_.size()));
    for (int i = 0; i < n; ++i) hypotheses->push_back(std::move(models_[i]));
    return n;
  }

  int64_t samples() const { return samples_; }
  int64_t degenerate_samples() const { return degenerate_samples_; }

 private:
  const E& estimator_;
  Sampler* sampler_;
  Randomizer* rng_;
  MinimalSample sample_;
  std::vector<Model> models_;
  int64_t samples_ = 0;
  int64_t degenerate_samples_ = 0;
};

}  // namespace marrt
