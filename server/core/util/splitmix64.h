// SplitMix64 (Steele, Lea, Flood, OOPSLA 2014): the server's seeded generator where a result must
// repeat on every platform (the place vocabulary's first centres, the loop detector's RANSAC),
// unlike <random>'s distributions. The renderer's, with its derived draws, is tools/synth/splitmix64.h.
#pragma once

#include <cstdint>

namespace marrt {

// The next draw of the generator whose state is *state (advanced).
inline uint64_t NextSplitMix64(uint64_t* state) {
  uint64_t z = (*state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

}  // namespace marrt
