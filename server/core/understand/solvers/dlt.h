// Shared linear algebra of the Solver module's linear solvers (thesis 4.4.4; 5.4.4 lists the
// 8-point algorithm and the SVD): Hartley's normalisation of image points, and null vectors of
// constraint matrices with nine unknowns — used by the normalised 8-point (fundamental_8pt.h) and
// 4-point homography (homography_4pt.h) solvers and by the 5-point solver's null space.
//
// R. Hartley, "In defense of the eight-point algorithm", IEEE PAMI 19(6), 1997: translate the
// points to their centroid and scale them to a mean distance of √2, so that the design matrix is
// well conditioned whatever the image units.
//
// Null spaces are computed without forming AᵀA (which squares the condition number): a minimal
// system (k < 9 rows) by Householder reflections of Aᵀ, whose last 9 − k columns of Q span the
// null space; an over-determined one by accumulating A's rows into a 9×9 triangular R with
// Givens rotations (no allocation, O(81) per row) and taking R's smallest right singular vector.
//
// Complexity: O(N) for the normalisation and for the accumulation, then constant.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <span>

#include <Eigen/Core>

namespace marrt {

using Vector9d = Eigen::Matrix<double, 9, 1>;
using Matrix9d = Eigen::Matrix<double, 9, 9>;

// T with T·(x, 1) centred on the points' centroid at mean distance √2. False when the points
// are non-finite or all coincide (no scale to normalise).
bool HartleyNormalization(std::span<const Eigen::Vector2d> points, Eigen::Matrix3d* t);

// Orthonormal basis of the null space of the k×9 matrix A, given as `at` = Aᵀ (9×k, k < 9).
// False when A has rank < k: the smallest |R_ii| of Aᵀ = Q·R is below `rank_tolerance` times
// the largest (repeated or otherwise dependent constraints).
template <int kRows>
bool NullSpaceOfRows(Eigen::Matrix<double, 9, kRows> at, Eigen::Matrix<double, 9, 9 - kRows>* basis,
                     double rank_tolerance = 1e-10);

// Accumulates the rows of an over-determined homogeneous system A·v = 0 into a 9×9 upper
// triangular R with RᵀR = AᵀA, by Givens rotations.
class DltAccumulator {
 public:
  void AddRow(const Vector9d& row);
  // The unit v minimising ‖A·v‖ (R's smallest right singular vector). False when it is not unique
  // — the second smallest singular value is below `rank_tolerance` times the largest — or the
  // rows are non-finite.
  bool NullVector(Vector9d* v, double rank_tolerance = 1e-8) const;

 private:
  Matrix9d r_ = Matrix9d::Zero();
};

// The null vector of a homogeneous system given row by row (`row(i)` returns row i as a
// Vector9d, i < num_rows ≥ 8): exact through NullSpaceOfRows when the system is minimal (eight
// rows), least squares through DltAccumulator otherwise. False for a rank-deficient system.
template <typename RowFunction>
bool DltNullVector(int num_rows, const RowFunction& row, Vector9d* v);

// ---------------------------------------------------------------------------------------------

template <typename RowFunction>
bool DltNullVector(int num_rows, const RowFunction& row, Vector9d* v) {
  if (num_rows < 8) return false;
  if (num_rows == 8) {
    Eigen::Matrix<double, 9, 8> at;
    for (int i = 0; i < 8; ++i) at.col(i) = row(i);
    Eigen::Matrix<double, 9, 1> basis;
    if (!NullSpaceOfRows<8>(at, &basis)) return false;
    *v = basis;
    return true;
  }
  DltAccumulator accumulator;
  for (int i = 0; i < num_rows; ++i) accumulator.AddRow(row(i));
  return accumulator.NullVector(v);
}

template <int kRows>
bool NullSpaceOfRows(Eigen::Matrix<double, 9, kRows> at, Eigen::Matrix<double, 9, 9 - kRows>* basis,
                     double rank_tolerance) {
  static_assert(kRows >= 1 && kRows < 9);
  if (!at.allFinite()) return false;
  Eigen::Matrix<double, 9, kRows> v = Eigen::Matrix<double, 9, kRows>::Zero();  // reflector k in column k
  double beta[kRows];
  double r_min = std::numeric_limits<double>::infinity(), r_max = 0.0;
  for (int k = 0; k < kRows; ++k) {
    const double norm = at.col(k).tail(9 - k).norm();
    const double alpha = at(k, k) > 0.0 ? -norm : norm;
    v.col(k).tail(9 - k) = at.col(k).tail(9 - k);
    v(k, k) -= alpha;
    const double vv = v.col(k).squaredNorm();
    beta[k] = vv > 0.0 ? 2.0 / vv : 0.0;
    for (int c = k + 1; c < kRows; ++c) at.col(c) -= (beta[k] * v.col(k).dot(at.col(c))) * v.col(k);
    r_min = std::min(r_min, std::abs(alpha));
    r_max = std::max(r_max, std::abs(alpha));
  }
  if (!(r_min > rank_tolerance * r_max)) return false;
  basis->setZero();
  for (int j = 0; j < 9 - kRows; ++j) {
    auto q = basis->col(j);
    q(kRows + j) = 1.0;
    for (int k = kRows - 1; k >= 0; --k) q -= (beta[k] * v.col(k).dot(q)) * v.col(k);
  }
  return true;
}

}  // namespace marrt
