#include "server/core/understand/randomizer.h"

#include <glog/logging.h>

#include <utility>

namespace marrt {
namespace {

uint64_t SplitMix64(uint64_t* x) {
  uint64_t z = (*x += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

constexpr uint64_t Rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

}  // namespace

void Randomizer::Reseed(uint64_t seed) {
  // splitmix64 never yields four zero words from one seed, so the state is always valid.
  uint64_t x = seed;
  for (uint64_t& word : state_) word = SplitMix64(&x);
  draws_ = 0;
}

uint64_t Randomizer::Next() {
  ++draws_;
  const uint64_t result = Rotl(state_[1] * 5, 7) * 9;
  const uint64_t t = state_[1] << 17;
  state_[2] ^= state_[0];
  state_[3] ^= state_[1];
  state_[1] ^= state_[2];
  state_[0] ^= state_[3];
  state_[2] ^= t;
  state_[3] = Rotl(state_[3], 45);
  return result;
}

uint64_t Randomizer::UniformInt(uint64_t n) {
  CHECK_GE(n, 1u) << "UniformInt needs a non-empty range";
  // 2^64 mod n, computed in 64 bits: the lowest draws that would bias x % n.
  const uint64_t threshold = (0 - n) % n;
  while (true) {
    const uint64_t x = Next();
    if (x >= threshold) return x % n;
  }
}

double Randomizer::UniformDouble() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }

void Randomizer::Shuffle(std::span<int> values) {
  for (size_t i = values.size(); i > 1; --i) {
    const size_t j = static_cast<size_t>(UniformInt(i));
    std::swap(values[i - 1], values[j]);
  }
}

}  // namespace marrt
