// The normalised 8-point solver (thesis 4.4.3–4.4.4, HyGe + Solver; 5.4.4: "8-point, linear,
// two-view geometry only"): the fundamental matrix from eight or more correspondences, and the
// essential matrix from eight or more correspondences in normalised image coordinates.
//
// H. C. Longuet-Higgins, "A computer algorithm for reconstructing a scene from two projections",
// Nature 293, 1981; R. Hartley, "In defense of the eight-point algorithm", IEEE PAMI 19(6), 1997.
// Each correspondence gives one linear equation x2ᵀ·F·x1 = 0 in F's nine entries; with the
// points Hartley-normalised (dlt.h) the least-squares solution is the smallest right singular
// vector of the design matrix. F is then forced to rank 2 (nearest rank-2 matrix, Frobenius) and
// de-normalised; for E the estimate is projected onto the essential manifold (singular values
// 1, 1, 0) instead.
//
// With exactly eight points this is a minimal solver (one solution); with more it is the
// non-minimal linear refinement of a fundamental matrix on its inliers.
// Complexity: O(N) to accumulate the 9×9 normal matrix, then constant (9×9 eigenproblem, 3×3 SVD).
#pragma once

#include <span>

#include <Eigen/Core>

namespace marrt {

// F with x2ᵀ·F·x1 = 0 (x1 in view 1, x2 in view 2, any image units; points as (x, y)), rank 2,
// ‖F‖_F = 1. False for fewer than eight points, mismatched sizes, non-finite coordinates or a
// degenerate configuration (rank of the design matrix below 8, e.g. repeated points or all
// points on a plane seen without parallax — a homography).
bool SolveFundamental8pt(std::span<const Eigen::Vector2d> x1, std::span<const Eigen::Vector2d> x2, Eigen::Matrix3d* f);

// E with x2ᵀ·E·x1 = 0 for normalised image coordinates, singular values (1, 1, 0). Same failure
// cases as SolveFundamental8pt.
bool SolveEssential8pt(std::span<const Eigen::Vector2d> x1, std::span<const Eigen::Vector2d> x2, Eigen::Matrix3d* e);

}  // namespace marrt
