#include "server/core/understand/triangulation.h"

#include <algorithm>
#include <cmath>

#include <Eigen/LU>

namespace marrt {

std::optional<Eigen::Vector3d> TriangulateDlt(const Rigid3d& cam1_from_world, const Rigid3d& cam2_from_world,
                                              const Eigen::Vector2d& xy1, const Eigen::Vector2d& xy2) {
  const Eigen::Matrix<double, 3, 4> p1 = cam1_from_world.Matrix3x4();
  const Eigen::Matrix<double, 3, 4> p2 = cam2_from_world.Matrix3x4();
  Eigen::Matrix4d a;
  a.row(0) = xy1.x() * p1.row(2) - p1.row(0);
  a.row(1) = xy1.y() * p1.row(2) - p1.row(1);
  a.row(2) = xy2.x() * p2.row(2) - p2.row(0);
  a.row(3) = xy2.y() * p2.row(2) - p2.row(1);
  // A·(X, 1) = 0 in least squares through the 3×3 normal equations: a closed-form solve, a few
  // dozen times faster than the 4×4 SVD and the same point up to noise-level differences.
  // Parallel rays make the normal matrix singular (the point lies at infinity).
  const Eigen::Matrix<double, 4, 3> a3 = a.leftCols<3>();
  const Eigen::Matrix3d normal = a3.transpose() * a3;
  const double scale = normal.trace();
  const double det = normal.determinant();
  if (!std::isfinite(det) || !(det > 1e-24 * scale * scale * scale)) return std::nullopt;
  const Eigen::Vector3d x = normal.inverse() * (a3.transpose() * -a.col(3));
  if (!x.allFinite() || x.squaredNorm() > 1e24) return std::nullopt;
  return x;
}

double ParallaxAngleDeg(const Rigid3d& cam1_from_world, const Rigid3d& cam2_from_world,
                        const Eigen::Vector3d& point_world) {
  const Eigen::Vector3d c1 = cam1_from_world.Inverse().translation;
  const Eigen::Vector3d c2 = cam2_from_world.Inverse().translation;
  const Eigen::Vector3d r1 = (point_world - c1).normalized();
  const Eigen::Vector3d r2 = (point_world - c2).normalized();
  const double cosine = std::clamp(r1.dot(r2), -1.0, 1.0);
  return std::acos(cosine) * 180.0 / M_PI;
}

std::optional<Eigen::Vector3d> TriangulateChecked(const Rigid3d& cam1_from_world, const Rigid3d& cam2_from_world,
                                                  const Eigen::Vector2d& xy1, const Eigen::Vector2d& xy2,
                                                  const TriangulationChecks& checks) {
  auto point = TriangulateDlt(cam1_from_world, cam2_from_world, xy1, xy2);
  if (!point) return std::nullopt;
  const Eigen::Vector3d x1 = cam1_from_world * *point;
  const Eigen::Vector3d x2 = cam2_from_world * *point;
  if (x1.z() <= 0.0 || x2.z() <= 0.0) return std::nullopt;
  if ((x1.hnormalized() - xy1).norm() > checks.max_reprojection_norm) return std::nullopt;
  if ((x2.hnormalized() - xy2).norm() > checks.max_reprojection_norm) return std::nullopt;
  if (ParallaxAngleDeg(cam1_from_world, cam2_from_world, *point) < checks.min_parallax_deg) return std::nullopt;
  return point;
}

}  // namespace marrt
