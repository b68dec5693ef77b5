// The 5-point essential-matrix solver (thesis 4.4.3–4.4.4, HyGe + Solver; 5.4.4: "resolution of
// 10th-degree polynomials"). The minimal solver behind the two-view hypotheses of the Scene
// Understander, and its hot spot: Preemptive RANSAC draws hundreds of 5-point samples a frame.
//
// D. Nistér, "An efficient solution to the five-point relative pose problem", IEEE PAMI 26(6),
// 2004. The five epipolar constraints x2ᵀ E x1 = 0 leave a 4-dimensional null space,
// E = x·X + y·Y + z·Z + W; the rank constraint det E = 0 and the trace constraint
// 2·E·Eᵀ·E − tr(E·Eᵀ)·E = 0 give ten cubics in (x, y, z), whose 20 monomials are reduced by
// Gauss–Jordan elimination; three combinations of the reduced rows form a 3×3 matrix of
// polynomials in z whose determinant is the tenth-degree polynomial of the paper. Its real roots
// are isolated with Sturm sequences (sturm.h) and (x, y) follow from the matrix's null vector.
//
// Complexity: constant — a 9×5 QR, 10×10 LU, a degree-10 Sturm chain; no heap allocation.
#pragma once

#include <array>
#include <span>

#include <Eigen/Core>

namespace marrt {

inline constexpr int kMaxEssential5ptSolutions = 10;
using Essential5ptSolutions = std::array<Eigen::Matrix3d, kMaxEssential5ptSolutions>;

// Essential matrices E with x2ᵀ·E·x1 = 0 for the five correspondences; x1, x2 are bearing vectors
// or homogeneous normalised image points (x, y, 1) of view 1 and view 2, so E = [t]ₓ·R for
// cam2_from_cam1 = (R, t). Writes up to 10 solutions, each scaled to ‖E‖_F = √2 (unit baseline),
// and returns how many; 0 for degenerate input (repeated points, rank-deficient constraints,
// non-finite coordinates).
int SolveEssential5pt(std::span<const Eigen::Vector3d, 5> x1, std::span<const Eigen::Vector3d, 5> x2,
                      Essential5ptSolutions* essentials);

}  // namespace marrt
