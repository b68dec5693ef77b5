#include "server/core/understand/solvers/dlt.h"

#include <cmath>

#include <Eigen/Eigenvalues>

namespace marrt {

bool HartleyNormalization(std::span<const Eigen::Vector2d> points, Eigen::Matrix3d* t) {
  if (points.empty()) return false;
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
  for (const Eigen::Vector2d& p : points) centroid += p;
  centroid /= static_cast<double>(points.size());
  double mean_distance = 0.0;
  for (const Eigen::Vector2d& p : points) mean_distance += (p - centroid).norm();
  mean_distance /= static_cast<double>(points.size());
  if (!std::isfinite(mean_distance) || !(mean_distance > 1e-300)) return false;
  const double s = M_SQRT2 / mean_distance;
  *t << s, 0.0, -s * centroid.x(),  //
      0.0, s, -s * centroid.y(),    //
      0.0, 0.0, 1.0;
  return true;
}

bool DltNullVector(const Matrix9d& ata, Vector9d* v, double rank_tolerance) {
  if (!ata.allFinite()) return false;
  const Eigen::SelfAdjointEigenSolver<Matrix9d> eig(ata);
  if (eig.info() != Eigen::Success) return false;
  const auto& values = eig.eigenvalues();  // ascending
  if (!(values(8) > 0.0) || values(1) <= rank_tolerance * values(8)) return false;
  *v = eig.eigenvectors().col(0);
  return true;
}

}  // namespace marrt
