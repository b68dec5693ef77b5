// The normalised 4-point homography solver (thesis 4.4.3–4.4.4, HyGe + Solver): the plane-induced
// (or pure-rotation) homography between two views, the model the Pose Estimator falls back to
// when the scene is planar and the essential matrix is ambiguous (pose/model_selection.h).
//
// Direct linear transformation (Hartley & Zisserman, "Multiple View Geometry", 2nd ed., algorithm
// 4.2) with Hartley's normalisation (dlt.h): each correspondence gives two rows of x2 × (H·x1) = 0;
// H is the smallest right singular vector of the normalised design matrix, de-normalised. With
// four points it is the minimal solver; with more, the linear least-squares refinement on inliers.
//
// Complexity: O(N) to accumulate the 9×9 normal matrix, then constant.
#pragma once

#include <span>

#include <Eigen/Core>

namespace marrt {

// H with x2 ~ H·x1 for four or more correspondences (x1 in view 1, x2 in view 2, as (x, y)),
// ‖H‖_F = 1, sign arbitrary. False for fewer than four points, mismatched sizes, non-finite
// coordinates, three collinear points in a 4-point sample, a rank-deficient design matrix or a
// (near-)singular result.
bool SolveHomography4pt(std::span<const Eigen::Vector2d> x1, std::span<const Eigen::Vector2d> x2, Eigen::Matrix3d* h);

}  // namespace marrt
