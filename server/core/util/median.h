// The median the pipeline uses wherever it summarises a spread of values (scene depth, depth
// ratios, residuals): the upper median, element n/2 of the sorted values, found in O(n) with
// std::nth_element. 0 for no values.
#pragma once

#include <algorithm>
#include <vector>

namespace marrt {

inline double Median(std::vector<double> values) {
  if (values.empty()) return 0.0;
  const auto mid = values.begin() + values.size() / 2;
  std::nth_element(values.begin(), mid, values.end());
  return *mid;
}

}  // namespace marrt
