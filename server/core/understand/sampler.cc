#include "server/core/understand/sampler.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <utility>

#include <glog/logging.h>

#include "absl/strings/str_cat.h"
#include "server/core/util/field_error.h"

namespace marrt {
namespace {

bool Contains(std::span<const int> values, int value) {
  return std::find(values.begin(), values.end(), value) != values.end();
}

// Duplicate draws tolerated for one slot before the exact O(N) draw takes over (only matters
// when a few observations hold nearly all the weight).
constexpr int kMaxDuplicateDraws = 32;

}  // namespace

absl::StatusOr<UniformSampler> UniformSampler::Create(int num_observations, int sample_size) {
  if (sample_size < 1) return InvalidField("sample_size", absl::StrCat("must be >= 1, got ", sample_size));
  if (num_observations < sample_size) {
    return InvalidField(
        "num_observations",
        absl::StrCat(num_observations, " observations are fewer than the minimal sample of ", sample_size));
  }
  return UniformSampler(num_observations, sample_size);
}

UniformSampler::UniformSampler(int num_observations, int sample_size)
    : sample_size_(sample_size), pool_(num_observations) {
  std::iota(pool_.begin(), pool_.end(), 0);
}

void DrawDistinct(Randomizer* rng, std::span<int> pool, int size, std::vector<int>* out) {
  const int n = static_cast<int>(pool.size());
  CHECK_LE(size, n);
  out->resize(size);
  for (int k = 0; k < size; ++k) {
    const int j = k + static_cast<int>(rng->UniformInt(static_cast<uint64_t>(n - k)));
    std::swap(pool[k], pool[j]);
    (*out)[k] = pool[k];
  }
}

void UniformSampler::DrawSample(Randomizer* rng, MinimalSample* sample) {
  DrawDistinct(rng, pool_, sample_size_, &sample->indices);
  sample->generator = 0;
  sample->node = -1;
}

absl::StatusOr<WeightedSampler> WeightedSampler::Create(std::span<const double> weights, int sample_size) {
  if (sample_size < 1) return InvalidField("sample_size", absl::StrCat("must be >= 1, got ", sample_size));
  int positive = 0;
  double total = 0.0;
  for (size_t i = 0; i < weights.size(); ++i) {
    if (!std::isfinite(weights[i]) || weights[i] < 0.0) {
      return InvalidField(absl::StrCat("weights[", i, "]"), absl::StrCat("must be finite and >= 0, got ", weights[i]));
    }
    positive += weights[i] > 0.0;
    total += weights[i];
  }
  if (!std::isfinite(total)) return InvalidField("weights", "their sum overflows");
  if (positive < sample_size) {
    return InvalidField("weights",
                        absl::StrCat(positive, " positive weights are fewer than the minimal sample of ", sample_size));
  }
  return WeightedSampler(weights, sample_size);
}

WeightedSampler::WeightedSampler(std::span<const double> weights, int sample_size)
    : sample_size_(sample_size), weights_(weights.begin(), weights.end()), cumulative_(weights.size()) {
  std::partial_sum(weights_.begin(), weights_.end(), cumulative_.begin());
}

int WeightedSampler::DrawExcluding(Randomizer* rng, std::span<const int> chosen) const {
  const double total = cumulative_.back();
  for (int attempt = 0; attempt < kMaxDuplicateDraws; ++attempt) {
    // The first cumulative weight above u: a zero-weight observation has none of the interval.
    const double u = rng->UniformDouble() * total;
    const int i = static_cast<int>(std::upper_bound(cumulative_.begin(), cumulative_.end(), u) - cumulative_.begin());
    if (i < static_cast<int>(weights_.size()) && weights_[i] > 0.0 && !Contains(chosen, i)) return i;
  }
  // Exact draw over the observations not chosen yet.
  double remaining = 0.0;
  int last = -1;
  for (int i = 0; i < static_cast<int>(weights_.size()); ++i) {
    if (weights_[i] > 0.0 && !Contains(chosen, i)) {
      remaining += weights_[i];
      last = i;
    }
  }
  double u = rng->UniformDouble() * remaining;
  for (int i = 0; i < static_cast<int>(weights_.size()); ++i) {
    if (weights_[i] <= 0.0 || Contains(chosen, i)) continue;
    if (u < weights_[i]) return i;
    u -= weights_[i];
  }
  return last;  // rounding left u past the end
}

void WeightedSampler::DrawSample(Randomizer* rng, MinimalSample* sample) {
  sample->indices.clear();
  for (int k = 0; k < sample_size_; ++k) sample->indices.push_back(DrawExcluding(rng, sample->indices));
  sample->generator = 0;
  sample->node = -1;
}

}  // namespace marrt
