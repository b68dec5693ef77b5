#include "server/core/understand/solvers/dlt.h"

#include <cmath>

#include <Eigen/SVD>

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

void DltAccumulator::AddRow(const Vector9d& row) {
  Vector9d a = row;
  for (int j = 0; j < 9; ++j) {
    if (a(j) == 0.0) continue;
    // Rotate (R_jj, a_j) onto (‖·‖, 0), carrying the rest of the row along.
    const double rho = std::hypot(r_(j, j), a(j));
    const double c = r_(j, j) / rho, s = a(j) / rho;
    for (int k = j; k < 9; ++k) {
      const double rk = r_(j, k), ak = a(k);
      r_(j, k) = c * rk + s * ak;
      a(k) = -s * rk + c * ak;
    }
  }
}

bool DltAccumulator::NullVector(Vector9d* v, double rank_tolerance) const {
  if (!r_.allFinite()) return false;
  const Eigen::JacobiSVD<Matrix9d> svd(r_, Eigen::ComputeFullV);
  const auto& sigma = svd.singularValues();  // descending
  if (!(sigma(0) > 0.0) || sigma(7) <= rank_tolerance * sigma(0)) return false;
  *v = svd.matrixV().col(8);
  return true;
}

}  // namespace marrt
