#include "server/core/understand/solvers/p3p.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/LU>

#include "server/core/understand/solvers/sturm.h"

namespace marrt {
namespace {

double Det(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) { return a.dot(b.cross(c)); }

// Coefficients (ascending) of det(A + γ·B), a cubic in γ: column-wise multilinearity.
std::array<double, 4> PencilDeterminant(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const auto a0 = a.col(0), a1 = a.col(1), a2 = a.col(2);
  const auto b0 = b.col(0), b1 = b.col(1), b2 = b.col(2);
  return {Det(a0, a1, a2), Det(b0, a1, a2) + Det(a0, b1, a2) + Det(a0, a1, b2),
          Det(a0, b1, b2) + Det(b0, a1, b2) + Det(b0, b1, a2), Det(b0, b1, b2)};
}

// The three law-of-cosines quadrics Λᵀ·M_ij·Λ = a_ij, with M_ij built from b_ij = −2·y_i·y_j.
struct Quadrics {
  double b12, b13, b23;
  double a12, a13, a23;

  Eigen::Vector3d Residual(const Eigen::Vector3d& l) const {
    return {l(0) * l(0) + l(1) * l(1) + b12 * l(0) * l(1) - a12, l(0) * l(0) + l(2) * l(2) + b13 * l(0) * l(2) - a13,
            l(1) * l(1) + l(2) * l(2) + b23 * l(1) * l(2) - a23};
  }
  Eigen::Matrix3d Jacobian(const Eigen::Vector3d& l) const {
    Eigen::Matrix3d j;
    j << 2 * l(0) + b12 * l(1), 2 * l(1) + b12 * l(0), 0.0,  //
        2 * l(0) + b13 * l(2), 0.0, 2 * l(2) + b13 * l(0),   //
        0.0, 2 * l(1) + b23 * l(2), 2 * l(2) + b23 * l(1);
    return j;
  }
};

Eigen::Matrix3d QuadricMatrix(int i, int j, double b) {
  Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
  m(i, i) = 1.0;
  m(j, j) = 1.0;
  m(i, j) = m(j, i) = 0.5 * b;
  return m;
}

// Gauss–Newton on the three quadrics; the algebraic path loses a few digits near degeneracies.
void RefineDepths(const Quadrics& quadrics, Eigen::Vector3d* l) {
  for (int iter = 0; iter < 5; ++iter) {
    const Eigen::Vector3d r = quadrics.Residual(*l);
    const Eigen::Matrix3d j = quadrics.Jacobian(*l);
    const double det = j.determinant();
    if (!(std::abs(det) > 1e-300)) return;
    const Eigen::Vector3d step = j.inverse() * r;
    if (!step.allFinite()) return;
    *l -= step;
    if (step.squaredNorm() <= 1e-30 * l->squaredNorm()) return;
  }
}

}  // namespace

int SolveP3p(std::span<const Eigen::Vector3d, 3> bearings, std::span<const Eigen::Vector3d, 3> points_world,
             P3pSolutions* cams_from_world) {
  const Eigen::Vector3d y[3] = {bearings[0].normalized(), bearings[1].normalized(), bearings[2].normalized()};
  const Eigen::Vector3d& x1 = points_world[0];
  const Eigen::Vector3d& x2 = points_world[1];
  const Eigen::Vector3d& x3 = points_world[2];
  if (!y[0].allFinite() || !y[1].allFinite() || !y[2].allFinite() || !x1.allFinite() || !x2.allFinite() ||
      !x3.allFinite()) {
    return 0;
  }
  const Eigen::Vector3d d12 = x1 - x2, d13 = x1 - x3;
  Quadrics q;
  q.a12 = d12.squaredNorm();
  q.a13 = d13.squaredNorm();
  q.a23 = (x2 - x3).squaredNorm();
  // Collinear or coincident world points leave the pose undetermined.
  const Eigen::Vector3d normal = d12.cross(d13);
  if (!(normal.squaredNorm() > 1e-20 * q.a12 * q.a13)) return 0;
  Eigen::Matrix3d x_frame;
  x_frame << d12, d13, normal;
  const Eigen::Matrix3d x_frame_inv = x_frame.inverse();

  const double c12 = y[0].dot(y[1]), c13 = y[0].dot(y[2]), c23 = y[1].dot(y[2]);
  if (std::max({c12, c13, c23}) > 1.0 - 1e-14) return 0;  // two identical rays
  q.b12 = -2.0 * c12;
  q.b13 = -2.0 * c13;
  q.b23 = -2.0 * c23;
  const Eigen::Matrix3d m12 = QuadricMatrix(0, 1, q.b12);
  const Eigen::Matrix3d m13 = QuadricMatrix(0, 2, q.b13);
  const Eigen::Matrix3d m23 = QuadricMatrix(1, 2, q.b23);
  // Homogeneous conics Λᵀ·D·Λ = 0 satisfied by every solution.
  const Eigen::Matrix3d d1 = q.a23 * m12 - q.a12 * m23;
  const Eigen::Matrix3d d2 = q.a23 * m13 - q.a13 * m23;

  const std::array<double, 4> cubic = PencilDeterminant(d1, d2);
  double gammas[3];
  const int num_gammas = RealRootsSturm<3>(cubic.data(), 3, gammas);

  // The degenerate conic to factor: the root whose D0 is indefinite (signature +, 0, −: two real
  // lines), preferring balanced non-zero eigenvalues (well-separated lines).
  double best_score = -1.0;
  Eigen::Vector3d line_a = Eigen::Vector3d::Zero(), line_b = Eigen::Vector3d::Zero();  // + and − eigenvectors
  double s = 0.0;
  for (int g = 0; g < num_gammas; ++g) {
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
    eig.computeDirect(d1 + gammas[g] * d2);
    const Eigen::Vector3d& e = eig.eigenvalues();  // ascending
    if (!(e(0) < 0.0 && e(2) > 0.0) || std::abs(e(1)) > std::min(-e(0), e(2))) continue;
    const double score = std::min(-e(0), e(2)) / std::max(-e(0), e(2));
    if (score <= best_score) continue;
    best_score = score;
    line_a = eig.eigenvectors().col(2);
    line_b = eig.eigenvectors().col(0);
    s = std::sqrt(-e(0) / e(2));
  }
  if (best_score < 0.0) return 0;

  // Scale each direction with the best-conditioned quadric (the longest world distance).
  const Eigen::Matrix3d* scale_m = &m12;
  double scale_a = q.a12;
  if (q.a13 > scale_a) scale_m = &m13, scale_a = q.a13;
  if (q.a23 > scale_a) scale_m = &m23, scale_a = q.a23;

  int count = 0;
  std::array<Eigen::Vector3d, kMaxP3pSolutions> depths;
  for (const double sign : {1.0, -1.0}) {
    // σ+·(a·Λ)² + σ−·(b·Λ)² = 0  ⇔  (a − sign·s·b)·Λ = 0 for one sign or the other.
    const Eigen::Vector3d u = line_a - sign * s * line_b;
    const Eigen::Vector3d p = u.unitOrthogonal();
    const Eigen::Vector3d r = u.cross(p).normalized();
    Eigen::Matrix<double, 3, 2> basis;
    basis << p, r;
    // On the line the two conics are proportional; intersect with the better-conditioned one.
    const Eigen::Matrix2d k1 = basis.transpose() * d1 * basis;
    const Eigen::Matrix2d k2 = basis.transpose() * d2 * basis;
    const Eigen::Matrix2d& k = k1.squaredNorm() >= k2.squaredNorm() ? k1 : k2;
    const double disc = k(0, 1) * k(0, 1) - k(0, 0) * k(1, 1);
    if (disc < 0.0) continue;
    // Roots of k00·t² + 2·k01·t + k11 = 0 (t = α/β), or of the reversed quadratic, stably.
    const bool in_alpha = std::abs(k(0, 0)) >= std::abs(k(1, 1));
    const double lead = in_alpha ? k(0, 0) : k(1, 1), tail = in_alpha ? k(1, 1) : k(0, 0);
    if (!(std::abs(lead) > 0.0)) continue;
    const double w = -(k(0, 1) + std::copysign(std::sqrt(disc), k(0, 1)));
    const double ratios[2] = {w / lead, w != 0.0 ? tail / w : 0.0};
    for (const double t : ratios) {
      const Eigen::Vector3d v = in_alpha ? Eigen::Vector3d(t * p + r) : Eigen::Vector3d(p + t * r);
      const double den = v.dot(*scale_m * v);
      if (!(den > 0.0)) continue;
      Eigen::Vector3d l = std::sqrt(scale_a / den) * v;
      if (l.maxCoeff() <= 0.0) l = -l;
      if (!(l.minCoeff() > 0.0)) continue;  // a point behind the camera
      RefineDepths(q, &l);
      if (!l.allFinite() || !(l.minCoeff() > 0.0)) continue;
      if (q.Residual(l).norm() > 1e-6 * (q.a12 + q.a13 + q.a23)) continue;
      const bool repeated = std::any_of(depths.begin(), depths.begin() + count, [&](const Eigen::Vector3d& o) {
        return (o - l).squaredNorm() <= 1e-18 * l.squaredNorm();
      });
      if (repeated || count == kMaxP3pSolutions) continue;
      // The rigid map of the difference vectors: camera-frame points c_i = λ_i·y_i.
      const Eigen::Vector3d c1 = l(0) * y[0], c2 = l(1) * y[1], c3 = l(2) * y[2];
      const Eigen::Vector3d e12 = c1 - c2, e13 = c1 - c3;
      Eigen::Matrix3d c_frame;
      c_frame << e12, e13, e12.cross(e13);
      const Eigen::Matrix3d rotation = c_frame * x_frame_inv;
      if (!rotation.allFinite()) continue;
      depths[count] = l;
      (*cams_from_world)[count] = Rigid3d(rotation, c1 - rotation * x1);
      (*cams_from_world)[count].translation = c1 - (*cams_from_world)[count].rotation * x1;
      ++count;
    }
  }
  return count;
}

}  // namespace marrt
