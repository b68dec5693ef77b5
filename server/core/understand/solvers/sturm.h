// Real roots of a univariate polynomial by Sturm sequences (thesis 4.4.4, Solver; 5.4.4: the
// 5-point algorithm's "resolution of 10th-degree polynomials"). Nistér (2004) isolates the real
// roots of the 5-point tenth-degree polynomial this way instead of solving a 10×10 companion
// eigenproblem: only the real roots are wanted, and a Sturm chain counts them on any interval.
//
// Method: the chain p0 = p, p1 = p', p_{k+1} = −rem(p_{k−1}, p_k) (each member rescaled by a
// positive factor, which keeps the sign pattern); the number of distinct real roots in (a, b] is
// V(a) − V(b), V counting sign changes along the chain. Intervals are bisected until each holds
// one root, which is then polished by Laguerre's method (cubically convergent, and fast from afar
// where Newton crawls when roots cluster) kept inside its bracket.
//
// Complexity: O(n²) to build the chain, O(n²) per chain evaluation (n = degree), a bounded number
// of bisections; no heap allocation (fixed-size arrays, n ≤ kMaxDegree).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>

namespace marrt {

// Real roots of c[0] + c[1]·x + … + c[n]·x^n, n ≤ kMaxDegree, in increasing order, written to
// `roots` (room for kMaxDegree). Leading coefficients that are negligible against the largest one
// are dropped (their roots lie near infinity). Returns the number of roots; 0 for a constant or
// non-finite polynomial. A multiple root is reported once.
template <int kMaxDegree>
int RealRootsSturm(const double* c, int n, double* roots);

// ---------------------------------------------------------------------------------------------
// Implementation.

namespace sturm_internal {

template <int N>
struct Chain {
  // poly[k] holds member k, ascending coefficients, degree deg[k]; `size` members.
  std::array<std::array<double, N + 1>, N + 1> poly{};
  std::array<int, N + 1> deg{};
  int size = 0;

  // Sign changes of the chain at x when it is generic: n + 1 members of degrees n, n−1, …, 0
  // (every remainder one degree lower). Fully unrolled Horner, branch-free counting; a member
  // that vanishes at x counts with the sign of its zero, which cannot change the count (its
  // neighbours then have opposite signs).
  template <int n>
  int SignChangesGeneric(double x) const {
    return SignChangesGenericImpl<n>(x, std::make_integer_sequence<int, n + 1>());
  }
  template <int n, int... k>
  int SignChangesGenericImpl(double x, std::integer_sequence<int, k...>) const {
    const double values[] = {Horner<n - k>(poly[k].data(), x)...};
    int changes = 0;
    for (int i = 1; i <= n; ++i) changes += std::signbit(values[i]) != std::signbit(values[i - 1]);
    return changes;
  }
  template <int d>
  static double Horner(const double* p, double x) {
    double v = p[d];
    for (int i = d - 1; i >= 0; --i) v = v * x + p[i];
    return v;
  }

  // Sign changes of the chain at x.
  int SignChanges(double x) const {
    int changes = 0;
    double last = 0.0;
    for (int k = 0; k < size; ++k) {
      const double* p = poly[k].data();
      double v = p[deg[k]];
      for (int i = deg[k] - 1; i >= 0; --i) v = v * x + p[i];
      if (v != 0.0) {
        if ((v < 0.0) != (last < 0.0) && last != 0.0) ++changes;
        last = v;
      }
    }
    return changes;
  }
};

inline double MaxAbs(const double* p, int n) {
  double m = 0.0;
  for (int i = 0; i <= n; ++i) m = std::max(m, std::abs(p[i]));
  return m;
}

// p(x) for p of degree n, by Horner's rule.
inline double Evaluate(const double* p, int n, double x) {
  double v = p[n];
  for (int i = n - 1; i >= 0; --i) v = v * x + p[i];
  return v;
}

// The root of p (degree n) in [lo, hi], where p changes sign once: Laguerre steps, falling back
// to bisection whenever a step would leave the bracket. Convergence is cubic, so a step below
// 1e-11 (relative) leaves an error far below double precision.
inline double PolishRoot(const double* p, int n, double lo, double hi) {
  double f_lo = Evaluate(p, n, lo);
  double x = 0.5 * (lo + hi);
  for (int iter = 0; iter < 100; ++iter) {
    double f = p[n], d1 = 0.0, d2 = 0.0;
    for (int i = n - 1; i >= 0; --i) {
      d2 = d2 * x + d1;
      d1 = d1 * x + f;
      f = f * x + p[i];
    }
    d2 *= 2.0;
    if (f == 0.0) return x;
    if ((f < 0.0) == (f_lo < 0.0)) {
      lo = x;
      f_lo = f;
    } else {
      hi = x;
    }
    // Laguerre's step.
    const double g = d1 / f;
    const double h = g * g - d2 / f;
    const double disc = std::max(0.0, (n - 1) * (n * h - g * g));
    const double sq = std::sqrt(disc);
    const double den = (g >= 0.0) ? g + sq : g - sq;
    const double step = (den != 0.0) ? n / den : hi - lo;
    if (std::abs(step) <= 1e-11 * std::max(1.0, std::abs(x))) return std::clamp(x - step, lo, hi);
    const double next = x - step;
    x = (next > lo && next < hi) ? next : 0.5 * (lo + hi);
    if (hi - lo <= 1e-15 * std::max(1.0, std::abs(x))) break;
  }
  return x;
}

}  // namespace sturm_internal

template <int kMaxDegree>
int RealRootsSturm(const double* c, int n, double* roots) {
  using sturm_internal::MaxAbs;
  static_assert(kMaxDegree >= 1);
  if (n > kMaxDegree || n < 1) return 0;
  const double scale = MaxAbs(c, n);
  if (!(scale > 0.0) || !std::isfinite(scale)) return 0;
  while (n > 0 && std::abs(c[n]) <= 1e-13 * scale) --n;
  if (n == 0) return 0;

  sturm_internal::Chain<kMaxDegree> chain;
  // p0: monic.
  {
    auto& p0 = chain.poly[0];
    const double inv = 1.0 / c[n];
    for (int i = 0; i <= n; ++i) p0[i] = c[i] * inv;
    chain.deg[0] = n;
    auto& p1 = chain.poly[1];
    for (int i = 1; i <= n; ++i) p1[i - 1] = p0[i] * (i / static_cast<double>(n));  // p0'/n, positive scale
    chain.deg[1] = n - 1;
    chain.size = 2;
  }
  // p_{k+1} = −rem(p_{k−1}, p_k), rescaled so its largest coefficient has magnitude 1.
  while (chain.deg[chain.size - 1] > 0) {
    const int k = chain.size - 1;
    std::array<double, kMaxDegree + 1> r = chain.poly[k - 1];
    int dr = chain.deg[k - 1];
    const auto& q = chain.poly[k];
    const int dq = chain.deg[k];
    const double lead = q[dq];
    for (; dr >= dq; --dr) {
      const double f = r[dr] / lead;
      for (int i = 0; i <= dq; ++i) r[dr - dq + i] -= f * q[i];
      r[dr] = 0.0;
    }
    const double before = MaxAbs(chain.poly[k - 1].data(), chain.deg[k - 1]);
    // Trim negligible leading terms of the remainder.
    while (dr > 0 && std::abs(r[dr]) <= 1e-14 * before) --dr;
    const double m = MaxAbs(r.data(), dr);
    if (dr < 0 || m <= 1e-14 * before) break;  // p_{k−1} and p_k share a factor: chain ends
    auto& next = chain.poly[k + 1];
    const double s = -1.0 / m;
    for (int i = 0; i <= dr; ++i) next[i] = r[i] * s;
    chain.deg[k + 1] = dr;
    ++chain.size;
  }

  // Fujiwara's bound on the magnitude of the roots of the monic p0.
  const auto& p0 = chain.poly[0];
  double bound = 0.0;
  for (int k = 1; k <= n; ++k) {
    const double a = std::abs(p0[n - k]) / (k == n ? 2.0 : 1.0);
    if (a > 0.0) bound = std::max(bound, std::pow(a, 1.0 / k));
  }
  bound = 2.0 * bound + 1e-12;
  if (!std::isfinite(bound)) return 0;

  const bool generic = n == kMaxDegree && chain.size == kMaxDegree + 1;
  const auto sign_changes = [&](double x) {
    return generic ? chain.template SignChangesGeneric<kMaxDegree>(x) : chain.SignChanges(x);
  };

  struct Interval {
    double lo, hi;
    int v_lo, v_hi;
  };
  std::array<Interval, kMaxDegree + 2> stack;
  int top = 0;
  stack[top++] = {-bound, bound, sign_changes(-bound), sign_changes(bound)};
  int count = 0;
  while (top > 0) {
    const Interval iv = stack[--top];
    const int inside = iv.v_lo - iv.v_hi;
    if (inside <= 0) continue;
    const double width = iv.hi - iv.lo;
    if (inside == 1) {
      const double f_lo = sturm_internal::Evaluate(p0.data(), n, iv.lo);
      const double f_hi = sturm_internal::Evaluate(p0.data(), n, iv.hi);
      if ((f_lo < 0.0) != (f_hi < 0.0)) {
        if (count < kMaxDegree) roots[count++] = sturm_internal::PolishRoot(p0.data(), n, iv.lo, iv.hi);
        continue;
      }
      // One root but no sign change at the ends (the root sits at an end): keep bisecting.
    }
    if (width <= 1e-15 * std::max(1.0, std::abs(iv.lo))) {
      // A cluster of roots closer than the resolution: report it once.
      if (count < kMaxDegree) roots[count++] = 0.5 * (iv.lo + iv.hi);
      continue;
    }
    const double mid = 0.5 * (iv.lo + iv.hi);
    const int v_mid = sign_changes(mid);
    // Only intervals that hold roots are kept (at most n disjoint ones, so the stack cannot
    // overflow); the upper half goes first so roots come out in increasing order.
    const int room = static_cast<int>(stack.size());
    if (v_mid > iv.v_hi && top < room) stack[top++] = {mid, iv.hi, v_mid, iv.v_hi};
    if (iv.v_lo > v_mid && top < room) stack[top++] = {iv.lo, mid, iv.v_lo, v_mid};
  }
  return count;
}

}  // namespace marrt
