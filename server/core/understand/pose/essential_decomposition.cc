#include "server/core/understand/pose/essential_decomposition.h"

#include <algorithm>

#include <Eigen/SVD>

#include "server/core/understand/triangulation.h"

namespace marrt {

std::array<Rigid3d, 4> RelativePosesFromEssential(const Eigen::Matrix3d& e) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(e, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d u = svd.matrixU(), v = svd.matrixV();
  // The third singular value is (ideally) zero, so the last singular vectors' signs are free.
  if (u.determinant() < 0.0) u.col(2) = -u.col(2);
  if (v.determinant() < 0.0) v.col(2) = -v.col(2);
  Eigen::Matrix3d w;
  w << 0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0;
  const Eigen::Matrix3d r1 = u * w * v.transpose();
  const Eigen::Matrix3d r2 = u * w.transpose() * v.transpose();
  const Eigen::Vector3d t = u.col(2);
  return {Rigid3d(r1, t), Rigid3d(r1, -t), Rigid3d(r2, t), Rigid3d(r2, -t)};
}

CheiralityVote SelectPoseByCheirality(const Eigen::Matrix3d& e, std::span<const Eigen::Vector2d> ref,
                                      std::span<const Eigen::Vector2d> cur, std::span<const int> indices,
                                      int max_points) {
  const std::array<Rigid3d, 4> poses = RelativePosesFromEssential(e);
  const Rigid3d identity;
  std::array<int, 4> votes{};
  CheiralityVote vote;
  const size_t n = indices.size();
  const size_t used = (max_points > 0 && n > static_cast<size_t>(max_points)) ? static_cast<size_t>(max_points) : n;
  for (size_t k = 0; k < used; ++k) {
    const int i = indices[used == n ? k : k * n / used];
    bool triangulated = false;
    for (int c : {0, 2}) {
      const auto x = TriangulateDlt(identity, poses[c], ref[i], cur[i]);
      if (!x) continue;
      triangulated = true;
      const double z1 = x->z(), z2 = (poses[c] * *x).z();
      if (z1 > 0.0 && z2 > 0.0) ++votes[c];
      if (z1 < 0.0 && z2 < 0.0) ++votes[c + 1];  // (R, −t) sees the mirrored point −x
    }
    vote.tested += triangulated;
  }
  const int best = static_cast<int>(std::max_element(votes.begin(), votes.end()) - votes.begin());
  vote.cur_from_ref = poses[best];
  vote.in_front = votes[best];
  votes[best] = -1;
  vote.second = std::max(0, *std::max_element(votes.begin(), votes.end()));
  return vote;
}

}  // namespace marrt
