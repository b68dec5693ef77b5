// Median wall time of a callable over repeated runs, for the tests that print (never assert) how
// long a shared-derivative path takes against the one it replaced.
#pragma once

#include <algorithm>
#include <chrono>
#include <functional>
#include <vector>

namespace marrt::testing_timing {

inline double MedianMicros(const std::function<void()>& run, int repeats) {
  std::vector<double> micros;
  for (int i = 0; i < repeats; ++i) {
    const auto start = std::chrono::steady_clock::now();
    run();
    micros.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count());
  }
  std::nth_element(micros.begin(), micros.begin() + repeats / 2, micros.end());
  return micros[repeats / 2];
}

}  // namespace marrt::testing_timing
