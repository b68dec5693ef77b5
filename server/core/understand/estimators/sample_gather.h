// The observations of one minimal sample, gathered into the fixed-size arrays the minimal
// solvers take (no allocation: this runs once per hypothesis). Shared by the estimators.
#pragma once

#include <array>
#include <cstddef>
#include <span>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace marrt {

// out[k] = points[sample[k]] for the first N indices of `sample` (which must hold at least N).
template <size_t N>
std::array<Eigen::Vector2d, N> GatherSample(std::span<const int> sample, std::span<const Eigen::Vector2d> points) {
  std::array<Eigen::Vector2d, N> out;
  for (size_t k = 0; k < N; ++k) out[k] = points[sample[k]];
  return out;
}

// The same as homogeneous 3-vectors (x, y, 1), for solvers on bearing-like input.
template <size_t N>
std::array<Eigen::Vector3d, N> GatherSampleHomogeneous(std::span<const int> sample,
                                                       std::span<const Eigen::Vector2d> points) {
  std::array<Eigen::Vector3d, N> out;
  for (size_t k = 0; k < N; ++k) out[k] = points[sample[k]].homogeneous();
  return out;
}

}  // namespace marrt
