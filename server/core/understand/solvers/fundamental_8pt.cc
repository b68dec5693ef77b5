#include "server/core/understand/solvers/fundamental_8pt.h"

#include <Eigen/Geometry>
#include <Eigen/SVD>

#include "server/core/understand/solvers/dlt.h"
#include "server/core/understand/solvers/essential_matrix.h"

namespace marrt {
namespace {

// The de-normalised least-squares solution of x2ᵀ·M·x1 = 0, before any rank constraint, and the
// normalising transforms (so that the constraint can be enforced in normalised coordinates).
bool SolveLinear(std::span<const Eigen::Vector2d> x1, std::span<const Eigen::Vector2d> x2, Eigen::Matrix3d* t1,
                 Eigen::Matrix3d* t2, Eigen::Matrix3d* m_normalized) {
  if (x1.size() != x2.size() || x1.size() < 8) return false;
  if (!HartleyNormalization(x1, t1) || !HartleyNormalization(x2, t2)) return false;
  const auto row = [&](int k) {
    const Eigen::Vector3d a = *t1 * x1[k].homogeneous();
    const Eigen::Vector3d b = *t2 * x2[k].homogeneous();
    Vector9d r;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) r(3 * i + j) = b(i) * a(j);
    }
    return r;
  };
  Vector9d v;
  if (!DltNullVector(static_cast<int>(x1.size()), row, &v)) return false;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) (*m_normalized)(i, j) = v(3 * i + j);
  }
  return true;
}

}  // namespace

bool SolveFundamental8pt(std::span<const Eigen::Vector2d> x1, std::span<const Eigen::Vector2d> x2, Eigen::Matrix3d* f) {
  Eigen::Matrix3d t1, t2, m;
  if (!SolveLinear(x1, x2, &t1, &t2, &m)) return false;
  // Nearest rank-2 matrix in normalised coordinates (Hartley 1997, section 4).
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Vector3d s = svd.singularValues();
  s(2) = 0.0;
  const Eigen::Matrix3d rank2 = svd.matrixU() * s.asDiagonal() * svd.matrixV().transpose();
  const Eigen::Matrix3d denormalized = t2.transpose() * rank2 * t1;
  const double norm = denormalized.norm();
  if (!(norm > 0.0) || !denormalized.allFinite()) return false;
  *f = denormalized / norm;
  return true;
}

bool SolveEssential8pt(std::span<const Eigen::Vector2d> x1, std::span<const Eigen::Vector2d> x2, Eigen::Matrix3d* e) {
  Eigen::Matrix3d t1, t2, m;
  if (!SolveLinear(x1, x2, &t1, &t2, &m)) return false;
  // The essential constraint holds in the original normalised image coordinates, not in Hartley's.
  const Eigen::Matrix3d denormalized = t2.transpose() * m * t1;
  if (!denormalized.allFinite()) return false;
  *e = ProjectToEssential(denormalized);
  return e->allFinite();
}

}  // namespace marrt
