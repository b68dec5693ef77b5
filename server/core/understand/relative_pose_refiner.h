// Non-minimal refinement of a relative pose (thesis 4.4.4, Solver): Levenberg–Marquardt over
// the rotation and the unit translation direction, minimising the Sampson error of the inlier
// correspondences under a robust (Cauchy) loss. Minimal solutions are noisy — a 5-point sample
// sees only five points — so the winner hypothesis is polished on all its inliers before it
// becomes a pose. Solved with Ceres; O(I·N) for I iterations and N inliers.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "server/core/util/rigid3.h"

namespace marrt {

struct RelativePoseRefinerOptions {
  // Scale of the Cauchy loss, in normalised units (pixels / focal length).
  double loss_scale = 1.0 / 500.0;
  int max_iterations = 25;
  absl::Status Check() const;
};

// Refines `cur_from_ref` (translation kept at unit length) from normalised correspondences.
// Returns false and leaves it unchanged when the refinement fails.
bool RefineRelativePose(const std::vector<Eigen::Vector2d>& ref, const std::vector<Eigen::Vector2d>& cur,
                        const RelativePoseRefinerOptions& options, Rigid3d* cur_from_ref);

// Sampson distance of one correspondence under the essential matrix of `cur_from_ref`.
double SampsonError(const Rigid3d& cur_from_ref, const Eigen::Vector2d& ref, const Eigen::Vector2d& cur);

}  // namespace marrt
