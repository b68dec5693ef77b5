// The Pose Estimator's homography half (thesis 4.4.6, PosEst): the motions a plane-induced
// homography factors into, and the physically valid one — the plane in front of the reference
// camera and every point in front of both cameras. A planar scene leaves the essential matrix
// ambiguous, so initialisation on a plane goes through here (model_selection.h decides when).
//
// O. Faugeras, F. Lustman, "Motion and structure from motion in a piecewise planar environment",
// IJPRAI 2(3), 1988 (also Malis & Vargas, INRIA RR-6303, 2007). For points X on the plane
// mᵀ·X = 1 in the reference frame (m = n_away / d), H = R + t·mᵀ. With H = U·diag(d1, d2, d3)·Vᵀ
// (U, V rotations, H scaled so that d2 = 1), the plane's directions are those H leaves at unit
// length; they fix m up to the signs ε1, ε3, then R is a rotation about the second axis and t
// follows, four solutions in two (R, t, m) / (R, −t, −m) pairs. The visibility of the observed
// points keeps one pair member; the other pair is told apart only when some observed rays would
// miss the alternative plane (a genuinely two-fold ambiguity otherwise, reported as such).
//
// Complexity: a 3×3 SVD, then O(N) per candidate.
#pragma once

#include <array>
#include <span>

#include <Eigen/Core>

#include "server/core/util/rigid3.h"

namespace marrt {

struct PlanarMotion {
  // cur_from_ref with the translation in units of the reference camera's distance to the plane.
  Rigid3d cur_from_ref;
  // Unit normal of the plane in the reference frame, pointing towards the reference camera: the
  // plane is {X : nᵀ·X + 1 = 0} in the same units, so H ∝ R − t·nᵀ.
  Eigen::Vector3d normal_ref = Eigen::Vector3d::Zero();
};

inline constexpr int kMaxHomographyDecompositions = 4;

// Decomposes H (any scale; the sign is taken so that x2 ~ +H·x1 for points in front of both
// cameras, which the caller ensures, e.g. by OrientHomography). Writes up to four motions and
// returns how many; motions 2k and 2k+1 share their rotation, (R, t, n) and (R, −t, −n).
// 0 for a non-finite or singular H. A pure rotation (d1 = d2 = d3) gives one
// motion with zero translation and no normal.
int DecomposeHomography(const Eigen::Matrix3d& h, std::array<PlanarMotion, kMaxHomographyDecompositions>* motions);

// ±H such that (H·x1)·(x2, 1) > 0 for most of the correspondences in `indices`: the sign for which
// depths along the rays are positive in both views.
Eigen::Matrix3d OrientHomography(const Eigen::Matrix3d& h, std::span<const Eigen::Vector2d> ref,
                                 std::span<const Eigen::Vector2d> cur, std::span<const int> indices);

struct PlanarMotionVote {
  PlanarMotion motion;  // the decomposition with the most points in front of both cameras
  int in_front = 0;
  int second = 0;  // the runner-up's count: close to in_front means the two-fold ambiguity
  int candidates = 0;
};

// Orients and decomposes H, then counts for every candidate the correspondences in `indices`
// whose ray meets the candidate plane in front of the reference camera and whose point lies in
// front of the current one. `candidates` is 0 when H does not decompose.
PlanarMotionVote SelectPlanarMotion(const Eigen::Matrix3d& h, std::span<const Eigen::Vector2d> ref,
                                    std::span<const Eigen::Vector2d> cur, std::span<const int> indices);

}  // namespace marrt
