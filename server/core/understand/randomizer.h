// Randomizer (thesis 4.4.1, complexity 5.4.1): the seeded pseudo-random source of the Scene
// Understander. Reproducible on every platform: its own generator (xoshiro256**, Blackman and
// Vigna 2018, seeded through splitmix64) and its own mappings to integers and doubles, because
// the standard library's distributions differ between implementations. The same seed gives
// the same samples, the same shuffles and so the same hypotheses on every compiler.
//
// Complexity: O(1) per draw (t_Randomizer = k_WarmUp + n_Samples·k_LGM); UniformInt rejects a
// draw with probability below n / 2^64, so in practice one draw per call.
#pragma once

#include <cstdint>
#include <span>

namespace marrt {

class Randomizer {
 public:
  explicit Randomizer(uint64_t seed = 0) { Reseed(seed); }

  // Restarts the sequence of `seed` and resets the draw count.
  void Reseed(uint64_t seed);

  // The next raw 64-bit output of the generator; every other call is built on it.
  uint64_t Next();

  // Uniform in [0, n), unbiased (draws below 2^64 mod n are rejected). n must be >= 1.
  uint64_t UniformInt(uint64_t n);

  // Uniform in [0, 1) from the top 53 bits of one draw.
  double UniformDouble();

  // Uniformly random permutation of `values` in place (Fisher–Yates, n - 1 UniformInt calls).
  void Shuffle(std::span<int> values);

  // Raw 64-bit outputs drawn since the last Reseed (rejections included).
  int64_t draws() const { return draws_; }

 private:
  uint64_t state_[4] = {0, 0, 0, 0};
  int64_t draws_ = 0;
};

}  // namespace marrt
