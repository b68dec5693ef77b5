// The synthetic scene's one source of randomness: SplitMix64 (Steele, Lea, Flood, "Fast
// splittable pseudorandom number generators", OOPSLA 2014) and the derived draws it needs, written
// out here rather than taken from <random>, whose distributions differ between standard libraries.
// Every draw is a pure function of the seed, so scenes, trajectories and noise are reproducible
// on any platform (the Gaussian uses std::log/std::cos, exact to the last bit only per libm).
#pragma once

#include <cmath>
#include <cstdint>

namespace marrt::synth {

class SplitMix64 {
 public:
  explicit SplitMix64(uint64_t seed) : state_(seed) {}

  uint64_t Next() {
    uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  // Uniform in [0, 1), 53 random bits.
  double Uniform01() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform01(); }
  // Uniform integer in [lo, hi]; the modulo bias (< 2^-32 for the ranges used here) is irrelevant.
  int UniformInt(int lo, int hi) {
    return lo + static_cast<int>(Next() % static_cast<uint64_t>(static_cast<int64_t>(hi) - lo + 1));
  }
  bool Bernoulli(double p) { return Uniform01() < p; }
  // Log-uniform in [lo, hi], lo > 0: as many draws per octave.
  double LogUniform(double lo, double hi) { return lo * std::exp(std::log(hi / lo) * Uniform01()); }
  // Standard normal by Box-Muller (one of the pair; simplicity beats speed here).
  double Gaussian() {
    const double u1 = 1.0 - Uniform01();  // (0, 1]
    const double u2 = Uniform01();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }

 private:
  uint64_t state_;
};

// A seed for stream `stream` derived from `seed`, so that independent uses (a texture per face,
// noise per frame) never share draws.
inline uint64_t MixSeed(uint64_t seed, uint64_t stream) {
  SplitMix64 a(seed ^ (stream * 0xD1B54A32D192ED03ull + 0x8CB92BA72F3D8DD7ull));
  a.Next();
  return a.Next();
}

}  // namespace marrt::synth
