#include "server/core/understand/solvers/essential_5pt.h"

#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>

#include "server/core/understand/solvers/dlt.h"
#include "server/core/understand/solvers/sturm.h"

namespace marrt {
namespace {

// Polynomials in (x, y, z) of degree ≤ 1, 2, 3, as coefficient arrays over fixed monomial lists.
struct Monomial {
  int x, y, z;
};
constexpr std::array<Monomial, 4> kDeg1 = {{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {0, 0, 0}}};
constexpr std::array<Monomial, 10> kDeg2 = {
    {{2, 0, 0}, {1, 1, 0}, {1, 0, 1}, {0, 2, 0}, {0, 1, 1}, {0, 0, 2}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {0, 0, 0}}};
// Nistér's order: the ten monomials eliminated first, then x·(z², z, 1), y·(z², z, 1), (z³, z², z, 1).
constexpr std::array<Monomial, 20> kDeg3 = {
    {{3, 0, 0}, {0, 3, 0}, {2, 1, 0}, {1, 2, 0}, {2, 0, 1}, {2, 0, 0}, {0, 2, 1}, {0, 2, 0}, {1, 1, 1}, {1, 1, 0},
     {1, 0, 2}, {1, 0, 1}, {1, 0, 0}, {0, 1, 2}, {0, 1, 1}, {0, 1, 0}, {0, 0, 3}, {0, 0, 2}, {0, 0, 1}, {0, 0, 0}}};

template <size_t K>
constexpr int IndexOf(const std::array<Monomial, K>& table, Monomial m) {
  for (size_t i = 0; i < K; ++i) {
    if (table[i].x == m.x && table[i].y == m.y && table[i].z == m.z) return static_cast<int>(i);
  }
  return -1;
}

template <size_t KA, size_t KB, size_t KR>
constexpr std::array<std::array<int, KB>, KA> ProductTable(const std::array<Monomial, KA>& a,
                                                           const std::array<Monomial, KB>& b,
                                                           const std::array<Monomial, KR>& r) {
  std::array<std::array<int, KB>, KA> t{};
  for (size_t i = 0; i < KA; ++i) {
    for (size_t j = 0; j < KB; ++j) t[i][j] = IndexOf(r, {a[i].x + b[j].x, a[i].y + b[j].y, a[i].z + b[j].z});
  }
  return t;
}

constexpr auto kMul11 = ProductTable(kDeg1, kDeg1, kDeg2);
constexpr auto kMul21 = ProductTable(kDeg2, kDeg1, kDeg3);

using Poly1 = std::array<double, 4>;
using Poly2 = std::array<double, 10>;
using Poly3 = std::array<double, 20>;

inline Poly2 Mul(const Poly1& a, const Poly1& b) {
  Poly2 r{};
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) r[kMul11[i][j]] += a[i] * b[j];
  }
  return r;
}

inline void MulAdd(const Poly2& a, const Poly1& b, double sign, Poly3* r) {
  for (int i = 0; i < 10; ++i) {
    const double s = sign * a[i];
    for (int j = 0; j < 4; ++j) (*r)[kMul21[i][j]] += s * b[j];
  }
}

inline Poly2 Sub(const Poly2& a, const Poly2& b) {
  Poly2 r;
  for (int i = 0; i < 10; ++i) r[i] = a[i] - b[i];
  return r;
}

// Univariate polynomials in z, ascending coefficients.
template <int A, int B>
inline std::array<double, A + B + 1> MulZ(const std::array<double, A + 1>& a, const std::array<double, B + 1>& b) {
  std::array<double, A + B + 1> r{};
  for (int i = 0; i <= A; ++i) {
    for (int j = 0; j <= B; ++j) r[i + j] += a[i] * b[j];
  }
  return r;
}

template <int N>
inline double EvalZ(const std::array<double, N + 1>& p, double z) {
  double v = p[N];
  for (int i = N - 1; i >= 0; --i) v = v * z + p[i];
  return v;
}

// One row <k>, <l> or <m> of Nistér's 3×3 polynomial matrix: coefficients of x, y and 1, each a
// polynomial in z, from reduced rows `a` (leading monomial m·z) and `b` (leading monomial m).
struct ZRow {
  std::array<double, 4> x, y;
  std::array<double, 5> one;
};

inline ZRow MakeZRow(const Eigen::Matrix<double, 10, 10, Eigen::RowMajor>& b, int row_a, int row_b) {
  // Columns of b: x·z², x·z, x, y·z², y·z, y, z³, z², z, 1.
  const auto xa = [&](int c) { return b(row_a, c); };
  const auto xb = [&](int c) { return b(row_b, c); };
  ZRow r;
  r.x = {xa(2), xa(1) - xb(2), xa(0) - xb(1), -xb(0)};
  r.y = {xa(5), xa(4) - xb(5), xa(3) - xb(4), -xb(3)};
  r.one = {xa(9), xa(8) - xb(9), xa(7) - xb(8), xa(6) - xb(7), -xb(6)};
  return r;
}

// How far E is from the essential manifold: ‖2·E·Eᵀ·E − tr(E·Eᵀ)·E‖ + |det E|, for ‖E‖_F = √2.
inline double EssentialConstraintResidual(const Eigen::Matrix3d& e) {
  const Eigen::Matrix3d eet = e * e.transpose();
  return (2.0 * eet * e - eet.trace() * e).norm() + std::abs(e.determinant());
}

// Gauss–Newton on the ten cubic constraints m·monomials(x, y, z) = 0, from a root of the
// univariate polynomial. Elimination and the polynomial's clustered roots can cost a few digits;
// the original constraints are well conditioned at an isolated solution, so two or three steps
// bring (x, y, z) back to full precision.
inline void PolishSolution(const Eigen::Matrix<double, 10, 20, Eigen::RowMajor>& m, double* x, double* y, double* z) {
  for (int iter = 0; iter < 3; ++iter) {
    const double px[4] = {1.0, *x, *x * *x, *x * *x * *x};
    const double py[4] = {1.0, *y, *y * *y, *y * *y * *y};
    const double pz[4] = {1.0, *z, *z * *z, *z * *z * *z};
    Eigen::Matrix<double, 20, 1> mono;
    Eigen::Matrix<double, 20, 3> d;
    for (int i = 0; i < 20; ++i) {
      const Monomial& t = kDeg3[i];
      mono(i) = px[t.x] * py[t.y] * pz[t.z];
      d(i, 0) = t.x > 0 ? t.x * px[t.x - 1] * py[t.y] * pz[t.z] : 0.0;
      d(i, 1) = t.y > 0 ? t.y * px[t.x] * py[t.y - 1] * pz[t.z] : 0.0;
      d(i, 2) = t.z > 0 ? t.z * px[t.x] * py[t.y] * pz[t.z - 1] : 0.0;
    }
    const Eigen::Matrix<double, 10, 1> r = m * mono;
    const Eigen::Matrix<double, 10, 3> j = m * d;
    const Eigen::Matrix3d jtj = j.transpose() * j;
    const Eigen::Vector3d step = jtj.ldlt().solve(j.transpose() * r);
    if (!step.allFinite()) return;
    *x -= step(0);
    *y -= step(1);
    *z -= step(2);
    if (step.squaredNorm() <= 1e-28 * (1.0 + *x * *x + *y * *y + *z * *z)) return;
  }
}

// E = x·X + y·Y + z·Z + W, scaled to ‖E‖_F = √2; false when it is not finite.
template <typename Basis>
inline bool ToEssential(const Basis& basis, double x, double y, double z, Eigen::Matrix3d* e) {
  const Eigen::Matrix<double, 9, 1> ev = x * basis.col(0) + y * basis.col(1) + z * basis.col(2) + basis.col(3);
  const double norm = ev.norm();
  if (!(norm > 0.0) || !std::isfinite(norm)) return false;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) (*e)(i, j) = ev(3 * i + j) * (M_SQRT2 / norm);
  }
  return true;
}

// Gauss–Jordan elimination with partial pivoting of the first ten columns of m: writes B with
// m ~ [I | B]. False when those columns are (numerically) singular.
inline bool EliminateLeadingMonomials(Eigen::Matrix<double, 10, 20, Eigen::RowMajor> m,
                                      Eigen::Matrix<double, 10, 10, Eigen::RowMajor>* b) {
  const double tiny = 1e-13 * m.cwiseAbs().maxCoeff();
  for (int c = 0; c < 10; ++c) {
    int pivot = c;
    for (int r = c + 1; r < 10; ++r) {
      if (std::abs(m(r, c)) > std::abs(m(pivot, c))) pivot = r;
    }
    if (!(std::abs(m(pivot, c)) > tiny)) return false;
    if (pivot != c) m.row(pivot).swap(m.row(c));
    m.row(c) *= 1.0 / m(c, c);
    for (int r = 0; r < 10; ++r) {
      if (r == c) continue;
      const double f = m(r, c);
      if (f != 0.0) m.row(r) -= f * m.row(c);
    }
  }
  *b = m.rightCols<10>();
  return b->allFinite();
}

}  // namespace

int SolveEssential5pt(std::span<const Eigen::Vector3d, 5> x1, std::span<const Eigen::Vector3d, 5> x2,
                      Essential5ptSolutions* essentials) {
  // Epipolar constraints, one row per correspondence over E's entries in row-major order.
  Eigen::Matrix<double, 9, 5> at;
  for (int p = 0; p < 5; ++p) {
    const Eigen::Vector3d a = x1[p].normalized();
    const Eigen::Vector3d b = x2[p].normalized();
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) at(3 * i + j, p) = b(i) * a(j);
    }
  }

  Eigen::Matrix<double, 9, 4> basis;  // X, Y, Z, W
  if (!NullSpaceOfRows<5>(at, &basis)) return 0;

  std::array<Poly1, 9> e;  // E's entries as polynomials x·X + y·Y + z·Z + W
  for (int k = 0; k < 9; ++k) e[k] = {basis(k, 0), basis(k, 1), basis(k, 2), basis(k, 3)};
  const auto entry = [&](int i, int j) -> const Poly1& { return e[3 * i + j]; };

  // Ten cubic constraints over Nistér's 20 monomials.
  Eigen::Matrix<double, 10, 20, Eigen::RowMajor> m;
  {
    Poly3 det{};
    MulAdd(Sub(Mul(entry(1, 1), entry(2, 2)), Mul(entry(1, 2), entry(2, 1))), entry(0, 0), 1.0, &det);
    MulAdd(Sub(Mul(entry(1, 2), entry(2, 0)), Mul(entry(1, 0), entry(2, 2))), entry(0, 1), 1.0, &det);
    MulAdd(Sub(Mul(entry(1, 0), entry(2, 1)), Mul(entry(1, 1), entry(2, 0))), entry(0, 2), 1.0, &det);
    for (int c = 0; c < 20; ++c) m(0, c) = det[c];

    // L = E·Eᵀ − ½·tr(E·Eᵀ)·I; the trace constraint is 2·L·E = 0.
    std::array<Poly2, 9> l;
    for (int i = 0; i < 3; ++i) {
      for (int k = i; k < 3; ++k) {
        Poly2 s = Mul(entry(i, 0), entry(k, 0));
        const Poly2 s1 = Mul(entry(i, 1), entry(k, 1));
        const Poly2 s2 = Mul(entry(i, 2), entry(k, 2));
        for (int t = 0; t < 10; ++t) s[t] += s1[t] + s2[t];
        l[3 * i + k] = s;
        l[3 * k + i] = s;
      }
    }
    Poly2 half_trace;
    for (int t = 0; t < 10; ++t) half_trace[t] = 0.5 * (l[0][t] + l[4][t] + l[8][t]);
    for (int i = 0; i < 3; ++i) {
      for (int t = 0; t < 10; ++t) l[4 * i][t] -= half_trace[t];
    }
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        Poly3 c{};
        for (int k = 0; k < 3; ++k) MulAdd(l[3 * i + k], entry(k, j), 1.0, &c);
        for (int t = 0; t < 20; ++t) m(1 + 3 * i + j, t) = c[t];
      }
    }
  }

  Eigen::Matrix<double, 10, 10, Eigen::RowMajor> b;
  if (!EliminateLeadingMonomials(m, &b)) return 0;

  // Rows of the reduced system, by leading monomial: 4 x²z, 5 x², 6 y²z, 7 y², 8 xyz, 9 xy.
  const ZRow k = MakeZRow(b, 4, 5);
  const ZRow l = MakeZRow(b, 6, 7);
  const ZRow n = MakeZRow(b, 8, 9);

  // det [k; l; n] = k_x·(l_y·n_1 − l_1·n_y) − k_y·(l_x·n_1 − l_1·n_x) + k_1·(l_x·n_y − l_y·n_x).
  std::array<double, 11> poly{};
  {
    std::array<double, 8> c_x, c_y;
    std::array<double, 7> c_1;
    const auto lyn1 = MulZ<3, 4>(l.y, n.one), l1ny = MulZ<4, 3>(l.one, n.y);
    const auto lxn1 = MulZ<3, 4>(l.x, n.one), l1nx = MulZ<4, 3>(l.one, n.x);
    const auto lxny = MulZ<3, 3>(l.x, n.y), lynx = MulZ<3, 3>(l.y, n.x);
    for (int i = 0; i < 8; ++i) {
      c_x[i] = lyn1[i] - l1ny[i];
      c_y[i] = lxn1[i] - l1nx[i];
    }
    for (int i = 0; i < 7; ++i) c_1[i] = lxny[i] - lynx[i];
    const auto t1 = MulZ<3, 7>(k.x, c_x), t2 = MulZ<3, 7>(k.y, c_y);
    const auto t3 = MulZ<4, 6>(k.one, c_1);
    for (int i = 0; i < 11; ++i) poly[i] = t1[i] - t2[i] + t3[i];
  }

  double roots[10];
  const int num_roots = RealRootsSturm<10>(poly.data(), 10, roots);

  int count = 0;
  for (int r = 0; r < num_roots; ++r) {
    const double z = roots[r];
    const Eigen::Vector3d rk(EvalZ<3>(k.x, z), EvalZ<3>(k.y, z), EvalZ<4>(k.one, z));
    const Eigen::Vector3d rl(EvalZ<3>(l.x, z), EvalZ<3>(l.y, z), EvalZ<4>(l.one, z));
    const Eigen::Vector3d rn(EvalZ<3>(n.x, z), EvalZ<3>(n.y, z), EvalZ<4>(n.one, z));
    // (x, y, 1) spans the null space of the (rank-2) matrix: the largest of the rows' cross products.
    Eigen::Vector3d v = rk.cross(rl);
    const Eigen::Vector3d v2 = rk.cross(rn), v3 = rl.cross(rn);
    if (v2.squaredNorm() > v.squaredNorm()) v = v2;
    if (v3.squaredNorm() > v.squaredNorm()) v = v3;
    if (!(std::abs(v(2)) > 1e-14 * v.norm())) continue;
    double x = v(0) / v(2), y = v(1) / v(2), zz = z;
    Eigen::Matrix3d& out = (*essentials)[count];
    if (!ToEssential(basis, x, y, zz, &out)) continue;
    const double residual = EssentialConstraintResidual(out);
    if (residual > 1e-11) {
      // Keep the polished solution only where it is closer to the essential manifold (near a
      // double root the Jacobian is nearly singular and Gauss–Newton may wander).
      PolishSolution(m, &x, &y, &zz);
      Eigen::Matrix3d polished;
      if (ToEssential(basis, x, y, zz, &polished) && EssentialConstraintResidual(polished) < residual) out = polished;
    }
    ++count;
  }
  return count;
}

}  // namespace marrt
