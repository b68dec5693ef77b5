// Shared pieces of the linear (DLT) solvers of the Solver module (thesis 4.4.4; 5.4.4 lists the
// 8-point algorithm and the SVD): Hartley's normalisation of the image points and the null vector
// of the 9-column design matrix, used by the normalised 8-point (fundamental_8pt.h) and 4-point
// homography (homography_4pt.h) solvers.
//
// R. Hartley, "In defense of the eight-point algorithm", IEEE PAMI 19(6), 1997: translate the
// points to their centroid and scale them to a mean distance of √2, so that the design matrix is
// well conditioned whatever the image units.
//
// Complexity: O(N) for the normalisation and for accumulating AᵀA, then a constant 9×9
// symmetric eigenproblem.
#pragma once

#include <span>

#include <Eigen/Core>

namespace marrt {

using Vector9d = Eigen::Matrix<double, 9, 1>;
using Matrix9d = Eigen::Matrix<double, 9, 9>;

// T with T·(x, 1) centred on the points' centroid at mean distance √2. False when the points
// are non-finite or all coincide (no scale to normalise).
bool HartleyNormalization(std::span<const Eigen::Vector2d> points, Eigen::Matrix3d* t);

// The unit vector v minimising vᵀ·(AᵀA)·v (the smallest right singular vector of A), from the
// accumulated normal matrix `ata`. False when that minimum is not unique — the second smallest
// eigenvalue is below `rank_tolerance` times the largest — i.e. the data leave a null space of
// dimension ≥ 2 (too few independent constraints, a degenerate configuration).
bool DltNullVector(const Matrix9d& ata, Vector9d* v, double rank_tolerance = 1e-10);

}  // namespace marrt
