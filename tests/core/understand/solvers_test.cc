// The Solver module's minimal and non-minimal solvers (thesis 4.4.4) on synthetic problems with
// exact ground truth: each recovers the true model among its solutions on exact data (to ~1e-8),
// stays close on noisy data, refuses degenerate samples (repeated, collinear, coplanar where it
// matters, non-finite) by returning no solution, and is deterministic.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include <ceres/ceres.h>
#include <gtest/gtest.h>
#include <Eigen/Geometry>
#include <Eigen/LU>

#include "server/core/understand/solvers/absolute_pose_refiner.h"
#include "server/core/understand/solvers/essential_5pt.h"
#include "server/core/understand/solvers/essential_matrix.h"
#include "server/core/understand/solvers/fundamental_8pt.h"
#include "server/core/understand/solvers/homography_4pt.h"
#include "server/core/understand/solvers/p3p.h"
#include "server/core/understand/solvers/reprojection_residual.h"
#include "server/core/understand/solvers/sturm.h"
#include "tests/core/understand/synthetic_geometry.h"

namespace marrt {
namespace {

using testing::EssentialDistance;
using testing::GeometryRng;
using testing::MakeAbsolutePoseScene;
using testing::MakeTwoViewScene;
using testing::TwoViewScene;
using testing::TwoViewSceneOptions;

constexpr double kFocal = 500.0;

// ---------------------------------------------------------------------------------------------
// Sturm root isolation.

TEST(SturmTest, FindsEveryRealRootOfAProductOfLinearFactors) {
  GeometryRng rng(11);
  for (int trial = 0; trial < 200; ++trial) {
    std::array<double, 10> roots_true;
    for (double& r : roots_true) r = rng.Uniform(-20.0, 20.0);
    std::sort(roots_true.begin(), roots_true.end());
    // Coefficients of Π (x − r_i), ascending.
    std::array<double, 11> c{};
    c[0] = 1.0;
    for (int k = 0; k < 10; ++k) {
      for (int i = k + 1; i >= 1; --i) c[i] = c[i - 1] - roots_true[k] * c[i];
      c[0] *= -roots_true[k];
    }
    double roots[10];
    const int n = RealRootsSturm<10>(c.data(), 10, roots);
    // Roots closer than ~1e-3 of each other are ill-conditioned for a degree-10 product; skip them.
    bool separated = true;
    for (int k = 1; k < 10; ++k) separated &= roots_true[k] - roots_true[k - 1] > 0.05;
    if (!separated) continue;
    ASSERT_EQ(n, 10) << "trial " << trial;
    for (int k = 0; k < 10; ++k) EXPECT_NEAR(roots[k], roots_true[k], 1e-6 * (1.0 + std::abs(roots_true[k])));
  }
}

TEST(SturmTest, IgnoresComplexRootsAndHandlesDegreeDrops) {
  // (x² + 1)(x − 2)(x + 3) = x⁴ + x³ − 5x² + x − 6.
  const double c[] = {-6.0, 1.0, -5.0, 1.0, 1.0};
  double roots[10];
  ASSERT_EQ(RealRootsSturm<10>(c, 4, roots), 2);
  EXPECT_NEAR(roots[0], -3.0, 1e-12);
  EXPECT_NEAR(roots[1], 2.0, 1e-12);
  // A zero leading coefficient: (x − 1)(x − 4) written as a cubic.
  const double q[] = {4.0, -5.0, 1.0, 0.0};
  ASSERT_EQ(RealRootsSturm<3>(q, 3, roots), 2);
  EXPECT_NEAR(roots[0], 1.0, 1e-12);
  EXPECT_NEAR(roots[1], 4.0, 1e-12);
  const double none[] = {1.0, 0.0, 1.0};  // x² + 1
  EXPECT_EQ(RealRootsSturm<10>(none, 2, roots), 0);
  const double nan[] = {1.0, std::numeric_limits<double>::quiet_NaN(), 1.0};
  EXPECT_EQ(RealRootsSturm<10>(nan, 2, roots), 0);
}

// ---------------------------------------------------------------------------------------------
// 5-point essential matrix.

struct FivePoints {
  std::array<Eigen::Vector3d, 5> x1, x2;
  Eigen::Matrix3d e_true;
};

FivePoints MakeFivePoints(GeometryRng* rng, double noise_px = 0.0, bool planar = false, bool bearings = false) {
  TwoViewSceneOptions o;
  o.num_points = 5;
  o.noise_px = noise_px;
  o.planar = planar;
  const TwoViewScene s = MakeTwoViewScene(o, rng);
  FivePoints p;
  for (int k = 0; k < 5; ++k) {
    p.x1[k] = s.ref[k].homogeneous();
    p.x2[k] = s.cur[k].homogeneous();
    if (bearings) {
      p.x1[k].normalize();
      p.x2[k].normalize();
    }
  }
  p.e_true = EssentialFromRelativePose(s.cur_from_ref);
  return p;
}

double BestDistance(const Essential5ptSolutions& solutions, int n, const Eigen::Matrix3d& e_true) {
  double best = std::numeric_limits<double>::infinity();
  for (int k = 0; k < n; ++k) best = std::min(best, EssentialDistance(solutions[k], e_true));
  return best;
}

TEST(Essential5ptTest, RecoversTheTrueEssentialMatrixOnExactData) {
  GeometryRng rng(1);
  constexpr int kTrials = 1000;
  int within_1e8 = 0;
  double worst = 0.0;
  for (int trial = 0; trial < kTrials; ++trial) {
    const FivePoints p = MakeFivePoints(&rng);
    Essential5ptSolutions solutions;
    const int n = SolveEssential5pt(p.x1, p.x2, &solutions);
    ASSERT_GE(n, 1);
    ASSERT_LE(n, 10);
    const double d = BestDistance(solutions, n, p.e_true);
    within_1e8 += d < 1e-8;
    worst = std::max(worst, d);
    // Every solution satisfies the five constraints and (up to the precision that near-double
    // roots allow) the essential constraints.
    for (int k = 0; k < n; ++k) {
      const Eigen::Matrix3d& e = solutions[k];
      EXPECT_NEAR(e.norm(), M_SQRT2, 1e-9);
      for (int i = 0; i < 5; ++i) EXPECT_NEAR(p.x2[i].dot(e * p.x1[i]), 0.0, 1e-9);
      const Eigen::Matrix3d eet = e * e.transpose();
      EXPECT_LT((2.0 * eet * e - eet.trace() * e).norm(), 1e-3);
    }
  }
  // Near-double roots cost a few digits now and then; the true solution is still there.
  EXPECT_GE(within_1e8, kTrials * 995 / 1000);
  EXPECT_LT(worst, 1e-2);
}

TEST(Essential5ptTest, AcceptsUnitBearingVectors) {
  GeometryRng rng(2);
  for (int trial = 0; trial < 100; ++trial) {
    const FivePoints p = MakeFivePoints(&rng, 0.0, false, /*bearings=*/true);
    Essential5ptSolutions solutions;
    const int n = SolveEssential5pt(p.x1, p.x2, &solutions);
    EXPECT_LT(BestDistance(solutions, n, p.e_true), 1e-7) << trial;
  }
}

TEST(Essential5ptTest, SolvesCoplanarPoints) {
  // The 5-point algorithm itself is not degenerate on a plane (Nistér 2004, section 1); the
  // two-fold ambiguity is the Pose Estimator's business.
  GeometryRng rng(3);
  for (int trial = 0; trial < 100; ++trial) {
    const FivePoints p = MakeFivePoints(&rng, 0.0, /*planar=*/true);
    Essential5ptSolutions solutions;
    const int n = SolveEssential5pt(p.x1, p.x2, &solutions);
    EXPECT_LT(BestDistance(solutions, n, p.e_true), 1e-6) << trial;
  }
}

TEST(Essential5ptTest, StaysCloseToTheTruthOnNoisyData) {
  GeometryRng rng(4);
  std::vector<double> best;
  for (int trial = 0; trial < 300; ++trial) {
    const FivePoints p = MakeFivePoints(&rng, /*noise_px=*/0.5);
    Essential5ptSolutions solutions;
    const int n = SolveEssential5pt(p.x1, p.x2, &solutions);
    if (n == 0) continue;
    best.push_back(BestDistance(solutions, n, p.e_true));
    // A minimal solver fits its own sample exactly, noise or not.
    for (int k = 0; k < n; ++k) {
      for (int i = 0; i < 5; ++i) EXPECT_NEAR(p.x2[i].dot(solutions[k] * p.x1[i]), 0.0, 1e-9);
    }
  }
  ASSERT_GT(best.size(), 290u);
  std::nth_element(best.begin(), best.begin() + best.size() / 2, best.end());
  EXPECT_LT(best[best.size() / 2], 0.2);
}

TEST(Essential5ptTest, ReturnsNoSolutionForDegenerateSamples) {
  GeometryRng rng(5);
  FivePoints p = MakeFivePoints(&rng);
  Essential5ptSolutions solutions;
  FivePoints repeated = p;
  repeated.x1[4] = repeated.x1[0];
  repeated.x2[4] = repeated.x2[0];
  EXPECT_EQ(SolveEssential5pt(repeated.x1, repeated.x2, &solutions), 0);
  FivePoints nan = p;
  nan.x1[2].x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(SolveEssential5pt(nan.x1, nan.x2, &solutions), 0);
  FivePoints inf = p;
  inf.x2[1].y() = std::numeric_limits<double>::infinity();
  EXPECT_EQ(SolveEssential5pt(inf.x1, inf.x2, &solutions), 0);
  FivePoints zero = p;
  zero.x1[3].setZero();
  EXPECT_EQ(SolveEssential5pt(zero.x1, zero.x2, &solutions), 0);
}

TEST(Essential5ptTest, IsDeterministic) {
  GeometryRng rng(6);
  const FivePoints p = MakeFivePoints(&rng, 0.3);
  Essential5ptSolutions a, b;
  const int na = SolveEssential5pt(p.x1, p.x2, &a);
  const int nb = SolveEssential5pt(p.x1, p.x2, &b);
  ASSERT_EQ(na, nb);
  for (int k = 0; k < na; ++k) EXPECT_EQ(a[k], b[k]);
}

// ---------------------------------------------------------------------------------------------
// Normalised 8-point.

TEST(Fundamental8ptTest, RecoversTheTrueFundamentalMatrixInPixels) {
  GeometryRng rng(7);
  Eigen::Matrix3d k;
  k << kFocal, 0, 320, 0, kFocal, 240, 0, 0, 1;
  for (int n : {8, 50}) {
    for (int trial = 0; trial < 100; ++trial) {
      TwoViewSceneOptions o;
      o.num_points = n;
      const TwoViewScene s = MakeTwoViewScene(o, &rng);
      std::vector<Eigen::Vector2d> p1, p2;
      for (int i = 0; i < n; ++i) {
        p1.push_back((k * s.ref[i].homogeneous()).hnormalized());
        p2.push_back((k * s.cur[i].homogeneous()).hnormalized());
      }
      const Eigen::Matrix3d f_true = k.inverse().transpose() * EssentialFromRelativePose(s.cur_from_ref) * k.inverse();
      Eigen::Matrix3d f;
      ASSERT_TRUE(SolveFundamental8pt(p1, p2, &f)) << n << " " << trial;
      EXPECT_LT(EssentialDistance(f, f_true), 1e-7) << n << " " << trial;  // pixel units cost a digit
      EXPECT_NEAR(f.determinant(), 0.0, 1e-12);
    }
  }
}

TEST(Fundamental8ptTest, EssentialVariantProjectsOntoTheEssentialManifold) {
  GeometryRng rng(8);
  for (double noise : {0.0, 0.5}) {
    std::vector<double> errors;
    for (int trial = 0; trial < 100; ++trial) {
      TwoViewSceneOptions o;
      o.num_points = noise == 0.0 ? 8 : 100;
      o.noise_px = noise;
      const TwoViewScene s = MakeTwoViewScene(o, &rng);
      Eigen::Matrix3d e;
      ASSERT_TRUE(SolveEssential8pt(s.ref, s.cur, &e));
      const Eigen::Vector3d sv = Eigen::JacobiSVD<Eigen::Matrix3d>(e).singularValues();
      EXPECT_NEAR(sv(0), 1.0, 1e-9);
      EXPECT_NEAR(sv(1), 1.0, 1e-9);
      EXPECT_NEAR(sv(2), 0.0, 1e-9);
      errors.push_back(EssentialDistance(e, EssentialFromRelativePose(s.cur_from_ref)));
    }
    std::nth_element(errors.begin(), errors.begin() + errors.size() / 2, errors.end());
    EXPECT_LT(errors[errors.size() / 2], noise == 0.0 ? 1e-8 : 0.02) << "noise " << noise;
  }
}

TEST(Fundamental8ptTest, RefusesTooFewCoplanarRepeatedOrNonFinitePoints) {
  GeometryRng rng(9);
  TwoViewSceneOptions o;
  o.num_points = 20;
  const TwoViewScene s = MakeTwoViewScene(o, &rng);
  Eigen::Matrix3d f;
  EXPECT_FALSE(SolveFundamental8pt(std::span(s.ref).first(7), std::span(s.cur).first(7), &f));
  EXPECT_FALSE(SolveFundamental8pt(std::span(s.ref).first(8), std::span(s.cur).first(9), &f));
  std::vector<Eigen::Vector2d> r(s.ref.begin(), s.ref.begin() + 8), c(s.cur.begin(), s.cur.begin() + 8);
  r[7] = r[0];
  c[7] = c[0];
  EXPECT_FALSE(SolveFundamental8pt(r, c, &f));
  r = std::vector<Eigen::Vector2d>(s.ref.begin(), s.ref.end());
  r[3].x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(SolveFundamental8pt(r, s.cur, &f));
  o.planar = true;
  const TwoViewScene plane = MakeTwoViewScene(o, &rng);
  EXPECT_FALSE(SolveFundamental8pt(plane.ref, plane.cur, &f));
  EXPECT_FALSE(SolveEssential8pt(plane.ref, plane.cur, &f));
}

// ---------------------------------------------------------------------------------------------
// Normalised 4-point homography.

Eigen::Matrix3d TrueHomography(const TwoViewScene& s) {
  // Points on nᵀ·X + d = 0: X2 = R·X + t = (R − t·nᵀ/d)·X.
  return s.cur_from_ref.RotationMatrix() -
         s.cur_from_ref.translation * s.plane_normal_ref.transpose() / s.plane_distance;
}

TEST(Homography4ptTest, RecoversThePlaneInducedHomography) {
  GeometryRng rng(10);
  for (int n : {4, 60}) {
    for (int trial = 0; trial < 200; ++trial) {
      TwoViewSceneOptions o;
      o.num_points = n;
      o.planar = true;
      const TwoViewScene s = MakeTwoViewScene(o, &rng);
      Eigen::Matrix3d h;
      ASSERT_TRUE(SolveHomography4pt(s.ref, s.cur, &h)) << n << " " << trial;
      EXPECT_LT(EssentialDistance(h, TrueHomography(s)), 1e-9) << n << " " << trial;
    }
  }
}

TEST(Homography4ptTest, StaysCloseOnNoisyData) {
  GeometryRng rng(12);
  std::vector<double> transfer;
  for (int trial = 0; trial < 100; ++trial) {
    TwoViewSceneOptions o;
    o.num_points = 100;
    o.planar = true;
    o.noise_px = 0.5;
    const TwoViewScene s = MakeTwoViewScene(o, &rng);
    Eigen::Matrix3d h;
    ASSERT_TRUE(SolveHomography4pt(s.ref, s.cur, &h));
    // Transfer error of the true (noise-free) points, in pixels.
    const Eigen::Matrix3d h_true = TrueHomography(s);
    double sum = 0.0;
    for (const Eigen::Vector3d& x : s.points_ref) {
      sum += ((h * x).hnormalized() - (h_true * x).hnormalized()).norm() * kFocal;
    }
    transfer.push_back(sum / s.points_ref.size());
  }
  std::nth_element(transfer.begin(), transfer.begin() + transfer.size() / 2, transfer.end());
  EXPECT_LT(transfer[transfer.size() / 2], 0.3);
}

TEST(Homography4ptTest, RefusesCollinearRepeatedAndNonFiniteSamples) {
  std::vector<Eigen::Vector2d> x1 = {{0, 0}, {1, 0}, {0, 1}, {1, 1}};
  std::vector<Eigen::Vector2d> x2 = {{0.1, 0}, {1.2, 0.1}, {0, 0.9}, {1.1, 1.0}};
  Eigen::Matrix3d h;
  EXPECT_TRUE(SolveHomography4pt(x1, x2, &h));
  auto collinear = x1;
  collinear[2] = {2, 0};
  EXPECT_FALSE(SolveHomography4pt(collinear, x2, &h));
  auto repeated = x2;
  repeated[3] = repeated[1];
  EXPECT_FALSE(SolveHomography4pt(x1, repeated, &h));
  auto nan = x1;
  nan[0].y() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(SolveHomography4pt(nan, x2, &h));
  EXPECT_FALSE(SolveHomography4pt(std::span(x1).first(3), std::span(x2).first(3), &h));
}

// ---------------------------------------------------------------------------------------------
// P3P (Lambda Twist).

double PoseDistance(const Rigid3d& a, const Rigid3d& b) {
  return (a.RotationMatrix() - b.RotationMatrix()).norm() + (a.translation - b.translation).norm();
}

TEST(P3pTest, RecoversTheTruePoseOnExactData) {
  GeometryRng rng(13);
  constexpr int kTrials = 1000;
  int within = 0;
  for (int trial = 0; trial < kTrials; ++trial) {
    const auto s = MakeAbsolutePoseScene(3, 0.0, kFocal, &rng);
    const std::array<Eigen::Vector3d, 3> bearings = {s.xy[0].homogeneous(), s.xy[1].homogeneous(),
                                                     s.xy[2].homogeneous()};
    const std::array<Eigen::Vector3d, 3> points = {s.points_world[0], s.points_world[1], s.points_world[2]};
    P3pSolutions solutions;
    const int n = SolveP3p(bearings, points, &solutions);
    ASSERT_GE(n, 1) << trial;
    double best = std::numeric_limits<double>::infinity();
    for (int k = 0; k < n; ++k) {
      best = std::min(best, PoseDistance(solutions[k], s.cam_from_world));
      // Every solution reprojects the three points exactly, in front of the camera.
      for (int i = 0; i < 3; ++i) {
        const Eigen::Vector3d c = solutions[k] * points[i];
        EXPECT_GT(c.z(), 0.0);
        EXPECT_LT((c.hnormalized() - s.xy[i]).norm(), 1e-8);
      }
    }
    within += best < 1e-8;
  }
  EXPECT_GE(within, kTrials * 998 / 1000);
}

TEST(P3pTest, StaysCloseOnNoisyData) {
  GeometryRng rng(14);
  std::vector<double> errors;
  for (int trial = 0; trial < 300; ++trial) {
    const auto s = MakeAbsolutePoseScene(3, 0.5, kFocal, &rng);
    const std::array<Eigen::Vector3d, 3> bearings = {s.xy[0].homogeneous(), s.xy[1].homogeneous(),
                                                     s.xy[2].homogeneous()};
    const std::array<Eigen::Vector3d, 3> points = {s.points_world[0], s.points_world[1], s.points_world[2]};
    P3pSolutions solutions;
    const int n = SolveP3p(bearings, points, &solutions);
    double best = std::numeric_limits<double>::infinity();
    for (int k = 0; k < n; ++k)
      best = std::min(best, RotationAngleDeg(solutions[k].rotation, s.cam_from_world.rotation));
    if (n > 0) errors.push_back(best);
  }
  ASSERT_GT(errors.size(), 280u);
  std::nth_element(errors.begin(), errors.begin() + errors.size() / 2, errors.end());
  EXPECT_LT(errors[errors.size() / 2], 0.5);  // degrees
}

TEST(P3pTest, ReturnsNoSolutionForDegenerateInput) {
  const std::array<Eigen::Vector3d, 3> bearings = {Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0.1, 0, 1),
                                                   Eigen::Vector3d(0, 0.1, 1)};
  P3pSolutions solutions;
  const std::array<Eigen::Vector3d, 3> collinear = {Eigen::Vector3d(0, 0, 5), Eigen::Vector3d(1, 0, 5),
                                                    Eigen::Vector3d(2, 0, 5)};
  EXPECT_EQ(SolveP3p(bearings, collinear, &solutions), 0);
  const std::array<Eigen::Vector3d, 3> coincident = {Eigen::Vector3d(0, 0, 5), Eigen::Vector3d(0, 0, 5),
                                                     Eigen::Vector3d(0, 1, 5)};
  EXPECT_EQ(SolveP3p(bearings, coincident, &solutions), 0);
  const std::array<Eigen::Vector3d, 3> points = {Eigen::Vector3d(0, 0, 5), Eigen::Vector3d(0.5, 0, 5),
                                                 Eigen::Vector3d(0, 0.5, 5)};
  EXPECT_GE(SolveP3p(bearings, points, &solutions), 1);
  auto same_ray = bearings;
  same_ray[2] = same_ray[0];
  EXPECT_EQ(SolveP3p(same_ray, points, &solutions), 0);
  auto nan = bearings;
  nan[1].x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(SolveP3p(nan, points, &solutions), 0);
}

TEST(P3pTest, IsDeterministic) {
  GeometryRng rng(15);
  const auto s = MakeAbsolutePoseScene(3, 0.5, kFocal, &rng);
  const std::array<Eigen::Vector3d, 3> bearings = {s.xy[0].homogeneous(), s.xy[1].homogeneous(), s.xy[2].homogeneous()};
  const std::array<Eigen::Vector3d, 3> points = {s.points_world[0], s.points_world[1], s.points_world[2]};
  P3pSolutions a, b;
  const int na = SolveP3p(bearings, points, &a);
  ASSERT_EQ(na, SolveP3p(bearings, points, &b));
  for (int k = 0; k < na; ++k) {
    EXPECT_EQ(a[k].rotation.coeffs(), b[k].rotation.coeffs());
    EXPECT_EQ(a[k].translation, b[k].translation);
  }
}

// ---------------------------------------------------------------------------------------------
// Non-minimal refinement of an absolute pose.

TEST(AbsolutePoseRefinerTest, PolishesAPerturbedPoseOnNoisyPoints) {
  GeometryRng rng(16);
  for (int trial = 0; trial < 20; ++trial) {
    const auto s = MakeAbsolutePoseScene(100, 0.5, kFocal, &rng);
    Rigid3d pose(Eigen::Quaterniond(Eigen::AngleAxisd(0.05, rng.UnitVector())) * s.cam_from_world.rotation,
                 s.cam_from_world.translation + 0.05 * rng.UnitVector());
    ASSERT_TRUE(RefineAbsolutePose(s.points_world, s.xy, AbsolutePoseRefinerOptions{}, &pose));
    EXPECT_LT(RotationAngleDeg(pose.rotation, s.cam_from_world.rotation), 0.1);
    EXPECT_LT((pose.translation - s.cam_from_world.translation).norm(), 0.02);
  }
  Rigid3d unchanged;
  EXPECT_FALSE(RefineAbsolutePose({}, {}, AbsolutePoseRefinerOptions{}, &unchanged));
  AbsolutePoseRefinerOptions bad;
  bad.loss_scale = 0.0;
  EXPECT_FALSE(bad.Check().ok());
}

struct CeresReprojectionCost {
  Eigen::Vector3d point;
  Eigen::Vector2d xy;
  template <typename T>
  bool operator()(const T* q, const T* t, T* residual) const {
    const T x[3] = {T(point.x()), T(point.y()), T(point.z())};
    ReprojectionResidual(q, t, x, xy, residual);
    return true;
  }
};

// The reference the refiner replaced: the same robust problem as a Ceres problem (quaternion
// manifold, Cauchy loss, dense QR), tolerances tightened so it runs to its minimum.
Rigid3d RefineWithCeres(const std::vector<Eigen::Vector3d>& points_world, const std::vector<Eigen::Vector2d>& xy,
                        double loss_scale, const Rigid3d& start) {
  using Cost = CeresReprojectionCost;
  const Eigen::Quaterniond q0 = start.rotation.normalized();
  double q[4] = {q0.w(), q0.x(), q0.y(), q0.z()};
  Eigen::Vector3d t = start.translation;
  ceres::Problem problem;
  for (size_t i = 0; i < xy.size(); ++i) {
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<Cost, 2, 4, 3>(new Cost{points_world[i], xy[i]}),
                             new ceres::CauchyLoss(loss_scale), q, t.data());
  }
  problem.SetManifold(q, new ceres::QuaternionManifold());
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = 100;
  options.function_tolerance = options.gradient_tolerance = options.parameter_tolerance = 1e-14;
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  return Rigid3d(Eigen::Quaterniond(q[0], q[1], q[2], q[3]).normalized(), t);
}

// Tracking's problems: a few hundred correspondences, 1 px noise, a tenth of them mismatched,
// started from a pose a frame's motion off. The hand-written Levenberg–Marquardt must land where
// Ceres lands (in the pipeline the two differed by at most 3e-4 degrees over 1919 calls).
TEST(AbsolutePoseRefinerTest, ReachesTheMinimumCeresReaches) {
  GeometryRng rng(17);
  const AbsolutePoseRefinerOptions options{2.0 / kFocal, 25};
  for (int trial = 0; trial < 20; ++trial) {
    auto s = MakeAbsolutePoseScene(300, 1.0, kFocal, &rng);
    for (int i = 0; i < 30; ++i) s.xy[i] = Eigen::Vector2d(rng.Uniform(-0.6, 0.6), rng.Uniform(-0.45, 0.45));
    const Rigid3d start(Eigen::Quaterniond(Eigen::AngleAxisd(0.01, rng.UnitVector())) * s.cam_from_world.rotation,
                        s.cam_from_world.translation + 0.02 * rng.UnitVector());
    Rigid3d ours = start;
    ASSERT_TRUE(RefineAbsolutePose(s.points_world, s.xy, options, &ours));
    const Rigid3d ceres = RefineWithCeres(s.points_world, s.xy, options.loss_scale, start);
    EXPECT_LT(RotationAngleDeg(ours.rotation, ceres.rotation), 1e-3) << "trial " << trial;
    EXPECT_LT((ours.translation - ceres.translation).norm(), 1e-4 * ceres.translation.norm()) << "trial " << trial;
    EXPECT_LT(RotationAngleDeg(ours.rotation, s.cam_from_world.rotation), 0.05) << "trial " << trial;
  }
}

}  // namespace
}  // namespace marrt
