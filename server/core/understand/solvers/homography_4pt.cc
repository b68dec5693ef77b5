#include "server/core/understand/solvers/homography_4pt.h"

#include <cmath>

#include <Eigen/Geometry>
#include <Eigen/LU>

#include "server/core/understand/solvers/dlt.h"

namespace marrt {
namespace {

// Whether a, b, c are collinear: twice the triangle's area against its longest edge squared.
bool Collinear(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
  const Eigen::Vector2d u = b - a, v = c - a;
  const double area2 = std::abs(u.x() * v.y() - u.y() * v.x());
  const double scale = std::max({u.squaredNorm(), v.squaredNorm(), (c - b).squaredNorm()});
  return !(area2 > 1e-9 * scale);
}

bool AnyThreeCollinear(std::span<const Eigen::Vector2d> p) {
  return Collinear(p[0], p[1], p[2]) || Collinear(p[0], p[1], p[3]) || Collinear(p[0], p[2], p[3]) ||
         Collinear(p[1], p[2], p[3]);
}

}  // namespace

bool SolveHomography4pt(std::span<const Eigen::Vector2d> x1, std::span<const Eigen::Vector2d> x2, Eigen::Matrix3d* h) {
  if (x1.size() != x2.size() || x1.size() < 4) return false;
  Eigen::Matrix3d t1, t2;
  if (!HartleyNormalization(x1, &t1) || !HartleyNormalization(x2, &t2)) return false;
  if (x1.size() == 4 && (AnyThreeCollinear(x1) || AnyThreeCollinear(x2))) return false;
  // x2 × (H·x1) = 0: two rows per correspondence (the third component is their combination).
  const auto row = [&](int i) {
    const Eigen::Vector3d a = t1 * x1[i / 2].homogeneous();
    const Eigen::Vector3d b = t2 * x2[i / 2].homogeneous();
    Vector9d r;
    if (i % 2 == 0) {
      r << 0.0, 0.0, 0.0, -b.z() * a, b.y() * a;
    } else {
      r << b.z() * a, 0.0, 0.0, 0.0, -b.x() * a;
    }
    return r;
  };
  Vector9d v;
  if (!DltNullVector(2 * static_cast<int>(x1.size()), row, &v)) return false;
  Eigen::Matrix3d hn;
  hn << v(0), v(1), v(2), v(3), v(4), v(5), v(6), v(7), v(8);
  const Eigen::Matrix3d denormalized = t2.inverse() * hn * t1;
  const double norm = denormalized.norm();
  if (!(norm > 0.0) || !denormalized.allFinite()) return false;
  *h = denormalized / norm;
  // A homography between two views of a plane is invertible.
  return std::abs(h->determinant()) > 1e-12;
}

}  // namespace marrt
