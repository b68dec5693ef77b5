#include "server/core/understand/pose/homography_decomposition.h"

#include <algorithm>
#include <cmath>

#include <Eigen/SVD>

namespace marrt {

int DecomposeHomography(const Eigen::Matrix3d& h, std::array<PlanarMotion, kMaxHomographyDecompositions>* motions) {
  if (!h.allFinite()) return 0;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  // A copy: through a reference gcc 12 (-O3) thinks the SVD's values may be uninitialised.
  const Eigen::Vector3d sigma = svd.singularValues();  // NOLINT(performance-unnecessary-copy-initialization)
  if (!(sigma(2) > 1e-12 * sigma(0))) return 0;
  Eigen::Matrix3d u = svd.matrixU(), v = svd.matrixV();
  // Rotations U, V; a flipped third column moves its sign onto d3.
  double d3 = sigma(2) / sigma(1);
  if (u.determinant() < 0.0) u.col(2) = -u.col(2), d3 = -d3;
  if (v.determinant() < 0.0) v.col(2) = -v.col(2), d3 = -d3;
  const double d1 = sigma(0) / sigma(1);
  const Eigen::Vector3d lambda(d1, 1.0, d3);
  const double spread = d1 * d1 - d3 * d3;
  if (std::abs(spread) <= 1e-12) {
    // Pure rotation: every direction keeps its length, H = R.
    (*motions)[0] =
        PlanarMotion{Rigid3d(Eigen::Matrix3d(u * v.transpose()), Eigen::Vector3d::Zero()), Eigen::Vector3d::Zero()};
    return 1;
  }
  const double x1 = std::sqrt(std::max(0.0, (d1 * d1 - 1.0) / spread));
  const double x3 = std::sqrt(std::max(0.0, (1.0 - d3 * d3) / spread));
  int count = 0;
  // Sign pairs ordered so that motions 2k and 2k+1 are (R, t, n) and (R, −t, −n).
  constexpr double kSigns[4][2] = {{1.0, 1.0}, {-1.0, -1.0}, {1.0, -1.0}, {-1.0, 1.0}};
  for (const auto& signs : kSigns) {
    // Λ = R' + t'·m'ᵀ with m' = (ε1·x1, 0, ε3·x3) (unit) and R' a rotation about the y axis.
    const Eigen::Vector3d m(signs[0] * x1, 0.0, signs[1] * x3);
    const double cos_theta = d3 * x1 * x1 + d1 * x3 * x3;
    const double sin_theta = (d1 - d3) * m.x() * m.z();
    Eigen::Matrix3d r;
    r << cos_theta, 0.0, -sin_theta, 0.0, 1.0, 0.0, sin_theta, 0.0, cos_theta;
    const Eigen::Vector3d t = lambda.asDiagonal() * m - r * m;
    // Back to the original frames: H/σ2 = U·Λ·Vᵀ = (U·R'·Vᵀ) + (U·t')·(V·m')ᵀ, so the plane is
    // (V·m')ᵀ·X = 1 and its normal towards the camera is −V·m'.
    (*motions)[count++] = PlanarMotion{Rigid3d(Eigen::Matrix3d(u * r * v.transpose()), u * t), -(v * m)};
  }
  return count;
}

Eigen::Matrix3d OrientHomography(const Eigen::Matrix3d& h, std::span<const Eigen::Vector2d> ref,
                                 std::span<const Eigen::Vector2d> cur, std::span<const int> indices) {
  int positive = 0;
  for (int i : indices) positive += (h * ref[i].homogeneous()).dot(cur[i].homogeneous()) > 0.0;
  return 2 * positive >= static_cast<int>(indices.size()) ? h : Eigen::Matrix3d(-h);
}

PlanarMotionVote SelectPlanarMotion(const Eigen::Matrix3d& h, std::span<const Eigen::Vector2d> ref,
                                    std::span<const Eigen::Vector2d> cur, std::span<const int> indices) {
  PlanarMotionVote vote;
  std::array<PlanarMotion, kMaxHomographyDecompositions> motions;
  vote.candidates = DecomposeHomography(OrientHomography(h, ref, cur, indices), &motions);
  std::array<int, kMaxHomographyDecompositions> counts{};
  for (int c = 0; c < vote.candidates; ++c) {
    const PlanarMotion& m = motions[c];
    if (m.normal_ref.isZero()) continue;  // pure rotation: no plane, no depths
    for (int i : indices) {
      // The ray through ref[i] meets the plane nᵀ·X + 1 = 0 at depth −1 / (nᵀ·x1).
      const Eigen::Vector3d ray = ref[i].homogeneous();
      const double denom = m.normal_ref.dot(ray);
      if (!(denom < 0.0)) continue;
      const Eigen::Vector3d x_cur = m.cur_from_ref * Eigen::Vector3d(ray * (-1.0 / denom));
      counts[c] += x_cur.z() > 0.0;
    }
  }
  if (vote.candidates == 0) return vote;
  const int best =
      static_cast<int>(std::max_element(counts.begin(), counts.begin() + vote.candidates) - counts.begin());
  vote.motion = motions[best];
  vote.in_front = counts[best];
  counts[best] = -1;
  vote.second = std::max(0, *std::max_element(counts.begin(), counts.begin() + vote.candidates));
  return vote;
}

}  // namespace marrt
