// The P3P minimal solver (thesis 4.4.3–4.4.4, HyGe + Solver applied to tracking): the camera pose
// from three 2D–3D correspondences, the hypothesis generator of the absolute-pose (PnP) robust
// estimation against the map.
//
// M. Persson, K. Nordberg, "Lambda Twist: An Accurate Fast Robust Perspective Three Point (P3P)
// Solver", ECCV 2018. With unit bearings y_i and depths λ_i, the law of cosines gives three
// quadrics λ_i² + λ_j² − 2·(y_i·y_j)·λ_i·λ_j = ‖x_i − x_j‖². Eliminating the right-hand sides
// leaves two homogeneous conics in Λ = (λ1, λ2, λ3); a degenerate member D0 = D1 + γ·D2 of their
// pencil (γ a real root of the cubic det(D1 + γ·D2) = 0) factors into two real lines through all
// their common points. Each line meets a conic in at most two points, giving up to four Λ, which
// are refined by Gauss–Newton on the three quadrics; the pose follows from the three camera-frame
// points by the rigid map of their difference vectors.
//
// Own implementation of the paper's mathematics. Complexity: constant (a cubic, a 3×3 symmetric
// eigenproblem, at most four 2×2 quadratics and 3×3 Gauss–Newton steps); no heap allocation.
#pragma once

#include <array>
#include <span>

#include <Eigen/Core>

#include "server/core/util/rigid3.h"

namespace marrt {

inline constexpr int kMaxP3pSolutions = 4;
using P3pSolutions = std::array<Rigid3d, kMaxP3pSolutions>;

// Poses cam_from_world with bearing_i ∝ cam_from_world·point_world_i and the points in front of
// the camera. `bearings` are viewing rays in the camera frame (unit or not, e.g. (x, y, 1) for
// normalised image points). Returns the number of solutions written (0–4); 0 for collinear or
// coincident world points, parallel rays or non-finite input.
int SolveP3p(std::span<const Eigen::Vector3d, 3> bearings, std::span<const Eigen::Vector3d, 3> points_world,
             P3pSolutions* cams_from_world);

}  // namespace marrt
