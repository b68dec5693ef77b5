// The Pose Estimator's essential-matrix half (thesis 4.4.6, PosEst; 5.4.6: "an ambiguity which
// requires simple computation over a fixed amount of possible poses (four precisely)"): the four
// relative poses an essential matrix factors into, and the one that puts the observed points in
// front of both cameras (cheirality), decided by triangulating them (triangulation.h).
//
// Hartley & Zisserman, "Multiple View Geometry", 2nd ed., result 9.19: with E = U·diag(1, 1, 0)·Vᵀ
// (U, V rotations) and W the rotation by 90° about z, R ∈ {U·W·Vᵀ, U·Wᵀ·Vᵀ} and t = ±u₃.
// Triangulating with (R, −t) gives the mirrored point of (R, t), so two triangulations per point
// score all four candidates. Complexity: a 3×3 SVD, then O(N) two-view triangulations.
#pragma once

#include <array>
#include <span>

#include <Eigen/Core>

#include "server/core/util/rigid3.h"

namespace marrt {

// The four candidates cam2_from_cam1 = (R, t) with [t]ₓ·R ∝ E and ‖t‖ = 1, ordered
// (R1, t), (R1, −t), (R2, t), (R2, −t).
std::array<Rigid3d, 4> RelativePosesFromEssential(const Eigen::Matrix3d& e);

struct CheiralityVote {
  Rigid3d cur_from_ref;  // the candidate with the most points in front of both cameras
  int in_front = 0;      // its count
  int second = 0;        // the runner-up's count (a clear winner has second ≪ in_front)
  int tested = 0;        // correspondences that triangulated at all
};

// Votes among RelativePosesFromEssential(e) with the correspondences ref[i] ↔ cur[i] (normalised
// coordinates) for i in `indices`; `max_points` > 0 spreads the test over at most that many of
// them (evenly), which is plenty to tell the candidates apart.
CheiralityVote SelectPoseByCheirality(const Eigen::Matrix3d& e, std::span<const Eigen::Vector2d> ref,
                                      std::span<const Eigen::Vector2d> cur, std::span<const int> indices,
                                      int max_points = 0);

}  // namespace marrt
