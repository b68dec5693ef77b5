// The pure-rotation estimator (estimators/rotation_estimator.h) and its robust facade
// (pure_rotation_estimator.h): a 2-point sample of a turning camera gives its rotation exactly,
// Refine recovers it from noisy bearings, and the facade finds it among outliers but refuses a
// camera that moved, because a rotation then leaves most tracks unexplained.
#include "server/core/understand/pure_rotation_estimator.h"

#include <numeric>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "server/core/understand/estimator.h"
#include "server/core/understand/estimators/rotation_estimator.h"
#include "tests/core/understand/synthetic_geometry.h"

namespace marrt {
namespace {

using testing::GeometryRng;
using testing::MakeTwoViewScene;
using testing::TestCamera;
using testing::TwoViewScene;
using testing::TwoViewSceneOptions;

static_assert(RefinableEstimator<RotationEstimator>);

constexpr double kFocal = 500.0;

double AngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle() * 180.0 / M_PI;
}

TwoViewScene Turning(uint64_t seed, double noise_px, int points = 200) {
  GeometryRng rng(seed);
  TwoViewSceneOptions o;
  o.num_points = points;
  o.baseline = 0.0;
  o.noise_px = noise_px;
  o.max_rotation_rad = 0.2;
  return MakeTwoViewScene(o, &rng);
}

TEST(RotationEstimatorTest, ATwoPointSampleGivesTheExactRotation) {
  const TwoViewScene s = Turning(31, 0.0);
  const RotationEstimator estimator(s.ref, s.cur);
  std::vector<RotationModel> models;
  estimator.Estimate(std::vector<int>{3, 70}, &models);
  ASSERT_EQ(models.size(), 1u);
  EXPECT_LT(AngleDeg(models[0].cur_from_ref, s.cur_from_ref.rotation.toRotationMatrix()), 1e-9);
  for (int i = 0; i < estimator.NumObservations(); ++i) EXPECT_LT(estimator.SquaredResidual(models[0], i), 1e-20);
}

TEST(RotationEstimatorTest, ParallelBearingsGiveNoModelAndRefineImproves) {
  const TwoViewScene s = Turning(32, 1.0);
  const RotationEstimator estimator(s.ref, s.cur);
  std::vector<RotationModel> models;
  estimator.Estimate(std::vector<int>{5, 5}, &models);
  EXPECT_TRUE(models.empty()) << "one bearing twice does not fix a rotation";
  estimator.Estimate(std::vector<int>{0, 1}, &models);
  ASSERT_EQ(models.size(), 1u);
  RotationModel model = models[0];
  const Eigen::Matrix3d truth = s.cur_from_ref.rotation.toRotationMatrix();
  const double before = AngleDeg(model.cur_from_ref, truth);
  std::vector<int> all(s.ref.size());
  std::iota(all.begin(), all.end(), 0);
  ASSERT_TRUE(estimator.Refine(all, &model));
  const double after = AngleDeg(model.cur_from_ref, truth);
  EXPECT_LT(after, before);
  EXPECT_LT(after, 0.05);  // 1 px noise on 200 bearings (0.024 deg measured)
  EXPECT_FALSE(estimator.Refine(std::vector<int>{4}, &model));
}

TEST(PureRotationEstimatorTest, FindsTheRotationAmongOutliers) {
  TwoViewScene s = Turning(33, 0.5, 300);
  GeometryRng rng(34);
  for (size_t i = 0; i < s.cur.size(); i += 10)
    s.cur[i] += Eigen::Vector2d(rng.Uniform(-0.1, 0.1), rng.Uniform(-0.1, 0.1));
  const PureRotationResult r = PureRotationEstimator(PureRotationOptions()).Estimate(s.ref, s.cur, TestCamera());
  ASSERT_TRUE(r.success) << r.reason;
  EXPECT_LT(AngleDeg(r.cur_from_ref, s.cur_from_ref.rotation.toRotationMatrix()), 0.05);
  EXPECT_GE(r.inlier_ratio, 0.85);
  ASSERT_EQ(r.parallax_px.size(), s.ref.size());
  std::vector<double> parallax = r.parallax_px;
  std::nth_element(parallax.begin(), parallax.begin() + parallax.size() / 2, parallax.end());
  EXPECT_LT(parallax[parallax.size() / 2], 1.5) << "a turning camera has no parallax beyond the noise";
}

TEST(PureRotationEstimatorTest, RefusesACameraThatMoved) {
  GeometryRng rng(35);
  TwoViewSceneOptions o;
  o.num_points = 200;
  o.baseline = 0.3;  // 0.3 units sideways at 4-8 units: tens of pixels of parallax
  o.lateral = true;
  o.noise_px = 0.5;
  const TwoViewScene s = MakeTwoViewScene(o, &rng);
  const PureRotationResult r = PureRotationEstimator(PureRotationOptions()).Estimate(s.ref, s.cur, TestCamera());
  EXPECT_FALSE(r.success);
  EXPECT_NE(r.reason.find("the camera moved"), std::string::npos) << r.reason;
}

TEST(PureRotationEstimatorTest, TooFewTracksAndBadOptionsSayWhy) {
  const TwoViewScene s = Turning(36, 0.0, 10);
  const PureRotationResult r = PureRotationEstimator(PureRotationOptions()).Estimate(s.ref, s.cur, TestCamera());
  EXPECT_FALSE(r.success);
  EXPECT_NE(r.reason.find("too few tracks"), std::string::npos) << r.reason;
  PureRotationOptions bad;
  bad.min_inlier_ratio = 1.5;
  EXPECT_NE(std::string(bad.Check().message()).find("rotation_only.min_inlier_ratio"), std::string::npos);
}

}  // namespace
}  // namespace marrt
