// Two-view initialisation, triangulation and PnP on synthetic correspondences with exact ground
// truth: they recover the motion, and they refuse degenerate pairs (pure rotation, too few points).
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "server/core/understand/pnp_estimator.h"
#include "server/core/understand/triangulation.h"
#include "server/core/understand/two_view_initializer.h"
#include "tests/core/understand/synthetic_geometry.h"

namespace marrt {
namespace {

constexpr double kFocal = 500.0;

using testing::TestCamera;

// Deterministic on every platform: uniform doubles from the raw 64-bit engine output.
class TestRng {
 public:
  explicit TestRng(uint64_t seed) : engine_(seed) {}
  double Uniform(double lo, double hi) { return lo + (hi - lo) * (static_cast<double>(engine_() >> 11) * 0x1.0p-53); }
  double Gaussian(double sigma) {
    const double u1 = std::max(Uniform(0, 1), 1e-300), u2 = Uniform(0, 1);
    return sigma * std::sqrt(-2 * std::log(u1)) * std::cos(2 * M_PI * u2);
  }

 private:
  std::mt19937_64 engine_;
};

struct Scene {
  std::vector<Eigen::Vector3d> points_world;
  std::vector<Eigen::Vector2d> xy1, xy2;
};

// Points in front of camera 1 (the world frame) seen by both cameras; noise in pixels.
Scene MakeScene(const Rigid3d& cam2_from_world, int n, double noise_px, uint64_t seed) {
  TestRng rng(seed);
  Scene s;
  while (static_cast<int>(s.points_world.size()) < n) {
    const Eigen::Vector3d x(rng.Uniform(-2, 2), rng.Uniform(-1.5, 1.5), rng.Uniform(2, 10));
    const Eigen::Vector3d x2 = cam2_from_world * x;
    if (x2.z() <= 0.5) continue;
    Eigen::Vector2d p1 = x.hnormalized(), p2 = x2.hnormalized();
    if (std::abs(p1.x()) > 0.6 || std::abs(p1.y()) > 0.45 || std::abs(p2.x()) > 0.6 || std::abs(p2.y()) > 0.45)
      continue;
    p1 += Eigen::Vector2d(rng.Gaussian(noise_px), rng.Gaussian(noise_px)) / kFocal;
    p2 += Eigen::Vector2d(rng.Gaussian(noise_px), rng.Gaussian(noise_px)) / kFocal;
    s.points_world.push_back(x);
    s.xy1.push_back(p1);
    s.xy2.push_back(p2);
  }
  return s;
}

Rigid3d GeneralMotion() {
  return Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(0.08, Eigen::Vector3d(0.2, 1, 0.1).normalized())),
                 Eigen::Vector3d(-0.4, 0.1, 0.3));
}

TEST(Triangulation, RecoversExactPoint) {
  const Rigid3d cam1;
  const Rigid3d cam2 = GeneralMotion();
  const Eigen::Vector3d x(0.3, -0.2, 5.0);
  const auto p = TriangulateDlt(cam1, cam2, x.hnormalized(), (cam2 * x).hnormalized());
  ASSERT_TRUE(p.has_value());
  EXPECT_LT((*p - x).norm(), 1e-9);
  EXPECT_GT(ParallaxAngleDeg(cam1, cam2, x), 1.0);
}

TEST(Triangulation, ChecksRefuseBehindCameraAndLowParallax) {
  const Rigid3d cam1;
  const Rigid3d cam2 = GeneralMotion();
  const Eigen::Vector3d x(0.3, -0.2, 5.0);
  TriangulationChecks checks;
  checks.min_parallax_deg = 30.0;
  EXPECT_FALSE(TriangulateChecked(cam1, cam2, x.hnormalized(), (cam2 * x).hnormalized(), checks).has_value());
  checks.min_parallax_deg = 0.5;
  EXPECT_TRUE(TriangulateChecked(cam1, cam2, x.hnormalized(), (cam2 * x).hnormalized(), checks).has_value());
  // Same ray from a camera that has only rotated: no depth to recover.
  const Rigid3d rotated(GeneralMotion().rotation, Eigen::Vector3d::Zero());
  EXPECT_FALSE(TriangulateChecked(cam1, rotated, x.hnormalized(), (rotated * x).hnormalized(), checks).has_value());
}

TEST(TwoViewInitializer, RecoversMotionUpToScaleWithOutliers) {
  const Rigid3d cam2_from_world = GeneralMotion();
  Scene s = MakeScene(cam2_from_world, 300, 0.5, 1);
  TestRng rng(2);
  for (int i = 0; i < 60; ++i) s.xy2[i] = Eigen::Vector2d(rng.Uniform(-0.6, 0.6), rng.Uniform(-0.45, 0.45));
  TwoViewInitializerOptions options;
  const TwoViewResult r = TwoViewInitializer(options).Initialize(s.xy1, s.xy2, TestCamera());
  ASSERT_TRUE(r.success) << r.reason;
  EXPECT_LT(RotationAngleDeg(r.cur_from_ref.rotation, cam2_from_world.rotation), 0.3);
  const double t_angle =
      std::acos(std::clamp(r.cur_from_ref.translation.normalized().dot(cam2_from_world.translation.normalized()), -1.0,
                           1.0)) *
      180 / M_PI;
  EXPECT_LT(t_angle, 2.0);
  EXPECT_NEAR(r.cur_from_ref.translation.norm(), 1.0, 1e-9);
  EXPECT_GT(static_cast<int>(r.points_ref.size()), 200);
}

TEST(TwoViewInitializer, RefusesPureRotation) {
  const Rigid3d rotation_only(GeneralMotion().rotation, Eigen::Vector3d::Zero());
  const Scene s = MakeScene(rotation_only, 300, 0.5, 3);
  const TwoViewResult r = TwoViewInitializer(TwoViewInitializerOptions()).Initialize(s.xy1, s.xy2, TestCamera());
  EXPECT_FALSE(r.success);
  EXPECT_FALSE(r.reason.empty());
}

TEST(TwoViewInitializer, RefusesTooFewPoints) {
  const Scene s = MakeScene(GeneralMotion(), 20, 0.5, 4);
  const TwoViewResult r = TwoViewInitializer(TwoViewInitializerOptions()).Initialize(s.xy1, s.xy2, TestCamera());
  EXPECT_FALSE(r.success);
  EXPECT_NE(r.reason.find("too few"), std::string::npos);
}

TEST(PnpEstimator, RecoversPoseWithOutliers) {
  const Rigid3d cam2_from_world = GeneralMotion();
  Scene s = MakeScene(cam2_from_world, 200, 0.5, 5);
  TestRng rng(6);
  for (int i = 0; i < 50; ++i) s.xy2[i] = Eigen::Vector2d(rng.Uniform(-0.6, 0.6), rng.Uniform(-0.45, 0.45));
  const PnpResult r = PnpEstimator(PnpOptions()).Estimate(s.points_world, s.xy2, TestCamera());
  ASSERT_TRUE(r.success) << r.reason;
  EXPECT_LT(RotationAngleDeg(r.cam_from_world.rotation, cam2_from_world.rotation), 0.1);
  EXPECT_LT((r.cam_from_world.translation - cam2_from_world.translation).norm(), 0.01);
  EXPECT_GE(static_cast<int>(r.inliers.size()), 140);
  EXPECT_LE(static_cast<int>(r.inliers.size()), 160);
}

// Tracking's shortcut: a close prediction is refined to the truth without drawing hypotheses; a
// prediction far off (a jerk the motion model missed) falls back to the robust scheme, which
// still finds the pose; with 40 % mismatches the prediction is not trusted either.
TEST(PnpEstimator, KeepsAGoodPredictionAndFallsBackFromABadOne) {
  const Rigid3d cam2_from_world = GeneralMotion();
  Scene s = MakeScene(cam2_from_world, 200, 0.5, 5);
  TestRng rng(6);
  for (int i = 0; i < 10; ++i) s.xy2[i] = Eigen::Vector2d(rng.Uniform(-0.6, 0.6), rng.Uniform(-0.45, 0.45));
  const PnpEstimator pnp{PnpOptions()};
  const Rigid3d close(Eigen::Quaterniond(Eigen::AngleAxisd(0.002, Eigen::Vector3d::UnitY())) * cam2_from_world.rotation,
                      cam2_from_world.translation + Eigen::Vector3d(0.003, 0.0, 0.0));
  const PnpResult kept = pnp.Estimate(s.points_world, s.xy2, TestCamera(), close);
  ASSERT_TRUE(kept.success) << kept.reason;
  EXPECT_TRUE(kept.from_prediction);
  EXPECT_LT(RotationAngleDeg(kept.cam_from_world.rotation, cam2_from_world.rotation), 0.1);
  EXPECT_LT((kept.cam_from_world.translation - cam2_from_world.translation).norm(), 0.01);
  EXPECT_GE(static_cast<int>(kept.inliers.size()), 185);

  const Rigid3d far(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX())) * cam2_from_world.rotation,
                    cam2_from_world.translation + Eigen::Vector3d(0.5, 0.2, 0.0));
  const PnpResult fallback = pnp.Estimate(s.points_world, s.xy2, TestCamera(), far);
  ASSERT_TRUE(fallback.success) << fallback.reason;
  EXPECT_FALSE(fallback.from_prediction);
  EXPECT_LT(RotationAngleDeg(fallback.cam_from_world.rotation, cam2_from_world.rotation), 0.1);

  for (int i = 0; i < 80; ++i) s.xy2[i] = Eigen::Vector2d(rng.Uniform(-0.6, 0.6), rng.Uniform(-0.45, 0.45));
  const PnpResult mismatched = pnp.Estimate(s.points_world, s.xy2, TestCamera(), cam2_from_world);
  ASSERT_TRUE(mismatched.success) << mismatched.reason;
  EXPECT_FALSE(mismatched.from_prediction);  // 60 % agree, fewer than the 80 % asked
  EXPECT_LT(RotationAngleDeg(mismatched.cam_from_world.rotation, cam2_from_world.rotation), 0.1);
}

TEST(PnpEstimator, RefusesTooFewPoints) {
  const Scene s = MakeScene(GeneralMotion(), 5, 0.5, 7);
  const PnpResult r = PnpEstimator(PnpOptions()).Estimate(s.points_world, s.xy2, TestCamera());
  EXPECT_FALSE(r.success);
}

TEST(Options, CheckNamesTheField) {
  TwoViewInitializerOptions o;
  o.ransac_threshold_px = -1;
  EXPECT_NE(std::string(o.Check().message()).find("inlier_threshold_px"), std::string::npos);
  PnpOptions p;
  p.min_inliers = 2;
  EXPECT_FALSE(p.Check().ok());
  PnpOptions ratio;
  ratio.prior_min_inlier_ratio = 0.0;
  EXPECT_NE(std::string(ratio.Check().message()).find("pnp.prior_min_inlier_ratio"), std::string::npos);
}

}  // namespace
}  // namespace marrt
