// The estimator adapters (thesis 4.4.3–4.4.5: HyGe's solvers behind the robust-scheme concept,
// HypE's residuals, the Solver's refinement): each satisfies the concept of estimator.h, its
// hypotheses from an exact sample explain every observation, Refine improves a noisy hypothesis
// on its inliers, and the input checks name what is wrong with bad correspondences.
#include <cmath>
#include <limits>
#include <numeric>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "server/core/understand/estimator.h"
#include "server/core/understand/estimators/absolute_pose_estimator.h"
#include "server/core/understand/estimators/correspondence_check.h"
#include "server/core/understand/estimators/essential_estimator.h"
#include "server/core/understand/estimators/fundamental_estimator.h"
#include "server/core/understand/estimators/homography_estimator.h"
#include "server/core/understand/estimators/plane_estimator.h"
#include "server/core/understand/estimators/residuals.h"
#include "server/core/understand/hypothesis_generator.h"
#include "server/core/understand/ransac.h"
#include "server/core/understand/solvers/essential_matrix.h"
#include "server/core/util/field_error.h"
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

static_assert(RefinableEstimator<EssentialEstimator>);
static_assert(RefinableEstimator<FundamentalEstimator>);
static_assert(RefinableEstimator<HomographyEstimator>);
static_assert(RefinableEstimator<AbsolutePoseEstimator>);
static_assert(MultiGeneratorEstimator<EssentialEstimator>);

std::vector<int> Iota(int n) {
  std::vector<int> v(n);
  std::iota(v.begin(), v.end(), 0);
  return v;
}

// The model among `models` with the smallest summed residual over all observations.
template <typename E>
typename E::Model Best(const E& estimator, const std::vector<typename E::Model>& models, double* sum_out) {
  double best = std::numeric_limits<double>::infinity();
  typename E::Model winner = models.front();
  for (const auto& m : models) {
    double sum = 0.0;
    for (int i = 0; i < estimator.NumObservations(); ++i) sum += estimator.SquaredResidual(m, i);
    if (sum < best) best = sum, winner = m;
  }
  *sum_out = best;
  return winner;
}

TEST(ResidualsTest, SampsonApproximatesTheGeometricDistance) {
  // E for a sideways translation: epipolar lines are horizontal, so a vertical offset δ of the
  // second point is (to first order) a geometric error of δ/√2 per image.
  const Eigen::Matrix3d e = EssentialFromRelativePose(Rigid3d(Eigen::Matrix3d::Identity(), Eigen::Vector3d(1, 0, 0)));
  const Eigen::Vector2d x1(0.1, 0.2);
  const double delta = 1e-3;
  EXPECT_NEAR(SampsonSquaredError(e, x1, x1 + Eigen::Vector2d(0.05, 0.0)), 0.0, 1e-20);
  EXPECT_NEAR(SampsonSquaredError(e, x1, x1 + Eigen::Vector2d(0.05, delta)), delta * delta / 2, 1e-12);
  EXPECT_NEAR(SymmetricEpipolarSquaredError(e, x1, x1 + Eigen::Vector2d(0.05, delta)), 2 * delta * delta, 1e-12);
  const Eigen::Matrix3d h = Eigen::Matrix3d::Identity();
  EXPECT_NEAR(SymmetricTransferSquaredError(h, h, x1, x1 + Eigen::Vector2d(delta, 0)), 2 * delta * delta, 1e-18);
  const Rigid3d cam_from_world;
  EXPECT_NEAR(ReprojectionSquaredError(cam_from_world, Eigen::Vector3d(0.2, 0.4, 2.0), x1), 0.0, 1e-20);
  EXPECT_EQ(ReprojectionSquaredError(cam_from_world, Eigen::Vector3d(0.2, 0.4, -2.0), x1), kInvalidSquaredResidual);
}

TEST(EssentialEstimatorTest, HypothesesFromAnExactSampleExplainEveryCorrespondence) {
  GeometryRng rng(21);
  TwoViewSceneOptions o;
  o.num_points = 60;
  const TwoViewScene s = MakeTwoViewScene(o, &rng);
  const EssentialEstimator estimator(s.ref, s.cur);
  EXPECT_EQ(estimator.NumObservations(), 60);
  std::vector<Eigen::Matrix3d> models;
  const std::vector<int> sample = {3, 17, 25, 40, 59};
  estimator.Estimate(sample, &models);
  ASSERT_FALSE(models.empty());
  double sum = 0.0;
  const Eigen::Matrix3d best = Best(estimator, models, &sum);
  EXPECT_LT(sum, 1e-20);
  EXPECT_LT(EssentialDistance(best, EssentialFromRelativePose(s.cur_from_ref)), 1e-8);
  // Every generator of the multi-generator interface: 8-point on general points.
  estimator.Estimate(std::vector<int>{0, 5, 10, 15, 20, 30, 40, 50}, EssentialEstimator::kEightPoint, &models);
  ASSERT_EQ(models.size(), 1u);
  EXPECT_LT(EssentialDistance(models[0], EssentialFromRelativePose(s.cur_from_ref)), 1e-8);
  estimator.Estimate(std::vector<int>{0, 1, 2}, EssentialEstimator::kEightPoint, &models);
  EXPECT_TRUE(models.empty());
}

TEST(EssentialEstimatorTest, HomographyGeneratorGivesTheEssentialMatrixOfAPlane) {
  GeometryRng rng(22);
  TwoViewSceneOptions o;
  o.num_points = 40;
  o.planar = true;
  const TwoViewScene s = MakeTwoViewScene(o, &rng);
  const EssentialEstimator estimator(s.ref, s.cur);
  std::vector<Eigen::Matrix3d> models;
  estimator.Estimate(std::vector<int>{0, 10, 20, 30}, EssentialEstimator::kHomography, &models);
  ASSERT_EQ(models.size(), 2u);
  const Eigen::Matrix3d e_true = EssentialFromRelativePose(s.cur_from_ref);
  EXPECT_LT(std::min(EssentialDistance(models[0], e_true), EssentialDistance(models[1], e_true)), 1e-8);
}

TEST(EssentialEstimatorTest, RefineImprovesANoisyHypothesis) {
  GeometryRng rng(23);
  int improved = 0;
  for (int trial = 0; trial < 10; ++trial) {
    TwoViewSceneOptions o;
    o.num_points = 200;
    o.noise_px = 1.0;
    const TwoViewScene s = MakeTwoViewScene(o, &rng);
    const EssentialEstimator estimator(s.ref, s.cur);
    std::vector<Eigen::Matrix3d> models;
    estimator.Estimate(std::vector<int>{0, 1, 2, 3, 4}, &models);
    ASSERT_FALSE(models.empty());
    double sum = 0.0;
    Eigen::Matrix3d e = Best(estimator, models, &sum);
    const Eigen::Matrix3d e_true = EssentialFromRelativePose(s.cur_from_ref);
    const double before = EssentialDistance(e, e_true);
    ASSERT_TRUE(estimator.Refine(Iota(200), &e));
    const double after = EssentialDistance(e, e_true);
    EXPECT_LT(after, 0.05);
    improved += after < before;
  }
  EXPECT_GE(improved, 9);
}

TEST(FundamentalEstimatorTest, EstimatesAndRefines) {
  GeometryRng rng(24);
  TwoViewSceneOptions o;
  o.num_points = 100;
  o.noise_px = 0.5;
  const TwoViewScene s = MakeTwoViewScene(o, &rng);
  const FundamentalEstimator estimator(s.ref, s.cur);
  std::vector<Eigen::Matrix3d> models;
  estimator.Estimate(std::vector<int>{0, 11, 22, 33, 44, 55, 66, 77}, &models);
  ASSERT_EQ(models.size(), 1u);
  Eigen::Matrix3d f = models[0];
  double before = 0.0, after = 0.0;
  for (int i = 0; i < 100; ++i) before += estimator.SquaredResidual(f, i);
  ASSERT_TRUE(estimator.Refine(Iota(100), &f));
  for (int i = 0; i < 100; ++i) after += estimator.SquaredResidual(f, i);
  EXPECT_LT(after, before);
  EXPECT_LT(std::sqrt(after / 100) * kFocal, 1.0);  // RMS Sampson distance under a pixel
  EXPECT_FALSE(estimator.Refine(std::vector<int>{1, 2, 3}, &f));
}

TEST(HomographyEstimatorTest, EstimatesAndRefinesOnAPlane) {
  GeometryRng rng(25);
  TwoViewSceneOptions o;
  o.num_points = 100;
  o.planar = true;
  o.noise_px = 0.5;
  const TwoViewScene s = MakeTwoViewScene(o, &rng);
  const HomographyEstimator estimator(s.ref, s.cur);
  std::vector<HomographyModel> models;
  estimator.Estimate(std::vector<int>{5, 30, 60, 90}, &models);
  ASSERT_EQ(models.size(), 1u);
  HomographyModel h = models[0];
  EXPECT_LT((h.cur_from_ref * h.ref_from_cur - Eigen::Matrix3d::Identity()).norm(), 1e-9);
  double before = 0.0, after = 0.0;
  for (int i = 0; i < 100; ++i) before += estimator.SquaredResidual(h, i);
  ASSERT_TRUE(estimator.Refine(Iota(100), &h));
  for (int i = 0; i < 100; ++i) after += estimator.SquaredResidual(h, i);
  EXPECT_LT(after, before);
  EXPECT_LT(std::sqrt(after / 200) * kFocal, 1.0);
}

TEST(AbsolutePoseEstimatorTest, EstimatesAndRefines) {
  GeometryRng rng(26);
  const auto s = MakeAbsolutePoseScene(100, 0.5, kFocal, &rng);
  const AbsolutePoseEstimator estimator(s.points_world, s.xy);
  std::vector<Rigid3d> models;
  estimator.Estimate(std::vector<int>{7, 42, 77}, &models);
  ASSERT_FALSE(models.empty());
  double sum = 0.0;
  Rigid3d pose = Best(estimator, models, &sum);
  ASSERT_TRUE(estimator.Refine(Iota(100), &pose));
  EXPECT_LT(RotationAngleDeg(pose.rotation, s.cam_from_world.rotation), 0.1);
  EXPECT_LT((pose.translation - s.cam_from_world.translation).norm(), 0.02);
  EXPECT_FALSE(estimator.Refine(std::vector<int>{1, 2}, &pose));
}

TEST(PlaneEstimatorTest, RansacFindsTheDominantPlaneAmongOutliers) {
  GeometryRng rng(61);
  const Eigen::Vector3d normal = Eigen::Vector3d(0.2, -0.9, 0.3).normalized();
  const double offset = 1.7;
  const Eigen::Vector3d u = normal.unitOrthogonal(), v = normal.cross(u);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 200; ++i) {
    points.push_back(-offset * normal + rng.Uniform(-3, 3) * u + rng.Uniform(-3, 3) * v + rng.Gaussian(0.005) * normal);
  }
  for (int i = 0; i < 150; ++i) points.emplace_back(rng.Uniform(-4, 4), rng.Uniform(-4, 4), rng.Uniform(-4, 4));
  const PlaneEstimator estimator(points);
  // Collinear samples give no plane.
  points.push_back({0, 0, 0});
  points.push_back({1, 1, 1});
  points.push_back({2, 2, 2});
  std::vector<Plane3d> models;
  const PlaneEstimator with_line(points);
  with_line.Estimate(std::vector<int>{350, 351, 352}, &models);
  EXPECT_TRUE(models.empty());
  RansacOptions options;
  options.robust.evaluator.inlier_threshold = 0.02;
  options.robust.seed = 5;
  const auto report = Ransac<PlaneEstimator>(options).Estimate(estimator);
  ASSERT_TRUE(report.ok()) << report.status();
  ASSERT_TRUE(report->success);
  Plane3d plane = report->model;
  if (plane.normal.dot(normal) < 0) plane = {-plane.normal, -plane.offset};
  EXPECT_LT(std::acos(std::min(1.0, plane.normal.dot(normal))) * 180 / M_PI, 0.5);
  EXPECT_NEAR(plane.offset, offset, 0.01);
  EXPECT_GE(report->inliers.size(), 195u);
  EXPECT_LE(report->inliers.size(), 205u);
}

TEST(CorrespondenceCheckTest, NamesTheFieldOfBadInput) {
  std::vector<Eigen::Vector2d> ref = {{0, 0}, {1, 0}, {0, 1}, {1, 1}, {0.5, 0.2}, {0.3, 0.8}};
  std::vector<Eigen::Vector2d> cur = ref;
  EXPECT_TRUE(CheckTwoViewCorrespondences(ref, cur, 5).ok());

  absl::Status s = CheckTwoViewCorrespondences(ref, std::span(cur).first(5), 5);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ErrorField(s), "correspondences.cur");

  s = CheckTwoViewCorrespondences(ref, cur, 8);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ErrorField(s), "correspondences");

  auto nan = ref;
  nan[4].y() = std::numeric_limits<double>::quiet_NaN();
  s = CheckTwoViewCorrespondences(nan, cur, 5);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ErrorField(s), "correspondences.ref[4]");
  auto inf = cur;
  inf[2].x() = -std::numeric_limits<double>::infinity();
  EXPECT_EQ(ErrorField(CheckTwoViewCorrespondences(ref, inf, 5)), "correspondences.cur[2]");

  std::vector<Eigen::Vector2d> dup = {ref[0], ref[1], ref[2], ref[0], ref[1], ref[2]};
  s = CheckTwoViewCorrespondences(dup, dup, 5);
  EXPECT_EQ(s.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(s.message().find("distinct"), absl::string_view::npos);

  std::vector<Eigen::Vector2d> line;
  for (int i = 0; i < 6; ++i) line.emplace_back(0.1 * i, 0.2 * i + 0.1);
  s = CheckTwoViewCorrespondences(line, cur, 5);
  EXPECT_EQ(s.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(ErrorField(s), "correspondences.ref");
  EXPECT_NE(s.message().find("collinear"), absl::string_view::npos);

  std::vector<Eigen::Vector3d> world = {{0, 0, 5}, {1, 0, 5}, {0, 1, 5}, {1, 1, 6}};
  std::vector<Eigen::Vector2d> xy = {{0, 0}, {0.2, 0}, {0, 0.2}, {0.16, 0.16}};
  EXPECT_TRUE(CheckAbsolutePoseCorrespondences(world, xy, 4).ok());
  std::vector<Eigen::Vector3d> world_line = {{0, 0, 5}, {1, 0, 5}, {2, 0, 5}, {3, 0, 5}};
  s = CheckAbsolutePoseCorrespondences(world_line, xy, 4);
  EXPECT_EQ(s.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(ErrorField(s), "correspondences.points_world");
  EXPECT_EQ(CheckAbsolutePoseCorrespondences(world, std::span(xy).first(2), 3).code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace marrt
