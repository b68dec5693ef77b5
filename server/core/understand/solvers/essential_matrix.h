// The essential matrix as an algebraic object (thesis 4.4.4, Solver): built from a relative pose,
// and the nearest essential matrix to a 3×3 estimate (the 8-point and any linear estimate of E
// leave the essential manifold). Decomposing E back into poses is the Pose Estimator's job
// (pose/essential_decomposition.h).
//
// An essential matrix has two equal singular values and a zero one (Hartley & Zisserman,
// "Multiple View Geometry", 2nd ed., result 9.18); the Frobenius-nearest one keeps the singular
// vectors and replaces the singular values by (1, 1, 0). Complexity: a 3×3 SVD.
#pragma once

#include <Eigen/Core>

#include "server/core/util/rigid3.h"

namespace marrt {

// [v]ₓ, with [v]ₓ·w = v × w.
Eigen::Matrix3d CrossProductMatrix(const Eigen::Vector3d& v);

// E = [t]ₓ·R for cam2_from_cam1 = (R, t), so that x2ᵀ·E·x1 = 0 for the same point seen in both.
Eigen::Matrix3d EssentialFromRelativePose(const Rigid3d& cam2_from_cam1);

// The essential matrix nearest to `m`, with singular values (1, 1, 0) (‖E‖_F = √2).
Eigen::Matrix3d ProjectToEssential(const Eigen::Matrix3d& m);

}  // namespace marrt
