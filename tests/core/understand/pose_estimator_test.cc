// The Pose Estimator, PosEst (thesis 4.4.6): the four poses of an essential matrix with the
// cheirality vote, the homography decomposition with the physically valid solution, E-versus-H
// selection (GRIC picks H on a plane, E on a general scene), and a clear status — never a wrong
// pose — for degenerate input: too few, repeated, collinear or non-finite points, coplanar points
// handed to the essential model, a pure rotation.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "server/core/understand/estimators/essential_estimator.h"
#include "server/core/understand/pose/essential_decomposition.h"
#include "server/core/understand/pose/homography_decomposition.h"
#include "server/core/understand/pose/model_selection.h"
#include "server/core/understand/pose/pose_estimator.h"
#include "server/core/understand/robust_estimation.h"
#include "server/core/understand/solvers/essential_matrix.h"
#include "server/core/understand/solvers/fundamental_8pt.h"
#include "server/core/understand/solvers/homography_4pt.h"
#include "server/core/util/field_error.h"
#include "tests/core/understand/synthetic_geometry.h"

namespace marrt {
namespace {

using testing::EssentialDistance;
using testing::GeometryRng;
using testing::MakeTwoViewScene;
using testing::TwoViewScene;
using testing::TwoViewSceneOptions;

double TranslationAngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180.0 / M_PI;
}

Eigen::Matrix3d TrueHomography(const TwoViewScene& s) {
  return s.cur_from_ref.RotationMatrix() -
         s.cur_from_ref.translation * s.plane_normal_ref.transpose() / s.plane_distance;
}

// The best 5-point essential matrix over a few samples (a stand-in for the robust scheme: the
// data here have no outliers), by the summed Sampson error.
Eigen::Matrix3d FivePointEssential(const TwoViewScene& s, GeometryRng* rng) {
  const EssentialEstimator estimator(s.ref, s.cur);
  std::vector<Eigen::Matrix3d> models;
  Eigen::Matrix3d best = Eigen::Matrix3d::Zero();
  double best_cost = std::numeric_limits<double>::infinity();
  const int n = static_cast<int>(s.ref.size());
  for (int trial = 0; trial < 30; ++trial) {
    std::vector<int> sample;
    while (sample.size() < 5) {
      const int i = static_cast<int>(rng->Uniform(0, n));
      if (std::find(sample.begin(), sample.end(), i) == sample.end()) sample.push_back(i);
    }
    estimator.Estimate(sample, &models);
    for (const auto& e : models) {
      double cost = 0.0;
      for (int i = 0; i < n; ++i) cost += std::min(estimator.SquaredResidual(e, i), 1e-4);
      if (cost < best_cost) best_cost = cost, best = e;
    }
  }
  return best;
}

TEST(EssentialDecompositionTest, TheTruePoseIsOneOfTheFourAndWinsTheCheiralityVote) {
  GeometryRng rng(31);
  for (int trial = 0; trial < 50; ++trial) {
    TwoViewSceneOptions o;
    o.num_points = 50;
    const TwoViewScene s = MakeTwoViewScene(o, &rng);
    const Eigen::Matrix3d e = EssentialFromRelativePose(s.cur_from_ref);
    int matches = 0;
    for (const Rigid3d& p : RelativePosesFromEssential(e)) {
      EXPECT_LT(EssentialDistance(EssentialFromRelativePose(p), e), 1e-9);
      matches += RotationAngleDeg(p.rotation, s.cur_from_ref.rotation) < 1e-6 &&
                 (p.translation - s.cur_from_ref.translation).norm() < 1e-9;
    }
    EXPECT_EQ(matches, 1);
    std::vector<int> all(50);
    std::iota(all.begin(), all.end(), 0);
    const CheiralityVote vote = SelectPoseByCheirality(e, s.ref, s.cur, all);
    EXPECT_EQ(vote.in_front, 50);
    EXPECT_LT(vote.second, 50);
    EXPECT_LT(RotationAngleDeg(vote.cur_from_ref.rotation, s.cur_from_ref.rotation), 1e-6);
    EXPECT_LT((vote.cur_from_ref.translation - s.cur_from_ref.translation).norm(), 1e-9);
  }
}

TEST(HomographyDecompositionTest, ReturnsTheTrueMotionAndPlaneUpToScale) {
  GeometryRng rng(32);
  for (int trial = 0; trial < 200; ++trial) {
    TwoViewSceneOptions o;
    o.num_points = 30;
    o.planar = true;
    o.baseline = rng.Uniform(0.2, 2.0);
    const TwoViewScene s = MakeTwoViewScene(o, &rng);
    // Any scale and sign of H.
    const Eigen::Matrix3d h = TrueHomography(s) * (trial % 2 ? -1.7 : 0.3);
    std::array<PlanarMotion, kMaxHomographyDecompositions> motions;
    const Eigen::Matrix3d oriented = OrientHomography(h, s.ref, s.cur, std::vector<int>{0, 1, 2, 3, 4, 5});
    const int n = DecomposeHomography(oriented, &motions);
    ASSERT_EQ(n, 4) << trial;
    int matches = 0;
    for (int k = 0; k < n; ++k) {
      const PlanarMotion& m = motions[k];
      matches += RotationAngleDeg(m.cur_from_ref.rotation, s.cur_from_ref.rotation) < 1e-6 &&
                 (m.cur_from_ref.translation - s.cur_from_ref.translation / s.plane_distance).norm() < 1e-8 &&
                 (m.normal_ref - s.plane_normal_ref).norm() < 1e-8;
    }
    EXPECT_EQ(matches, 1) << trial;
  }
}

TEST(HomographyDecompositionTest, PureRotationHasNoTranslation) {
  const Eigen::Matrix3d r = Eigen::AngleAxisd(0.2, Eigen::Vector3d(0.3, 1, 0).normalized()).toRotationMatrix();
  std::array<PlanarMotion, kMaxHomographyDecompositions> motions;
  ASSERT_EQ(DecomposeHomography(2.0 * r, &motions), 1);
  EXPECT_LT((motions[0].cur_from_ref.RotationMatrix() - r).norm(), 1e-9);
  EXPECT_TRUE(motions[0].cur_from_ref.translation.isZero());
  EXPECT_EQ(DecomposeHomography(Eigen::Matrix3d::Zero(), &motions), 0);
}

TEST(ModelSelectionTest, GricPicksTheHomographyOnAPlaneAndTheEssentialMatrixOtherwise) {
  GeometryRng rng(33);
  for (int trial = 0; trial < 20; ++trial) {
    for (const bool planar : {true, false}) {
      TwoViewSceneOptions o;
      o.num_points = 150;
      o.noise_px = 0.5;
      o.planar = planar;
      TwoViewScene s = MakeTwoViewScene(o, &rng);
      const Eigen::Matrix3d e = FivePointEssential(s, &rng);
      Eigen::Matrix3d h;
      ASSERT_TRUE(SolveHomography4pt(s.ref, s.cur, &h));
      // Half as many outliers again, which fit neither model: they must not sway the choice.
      for (int i = 0; i < 75; ++i) {
        s.ref.emplace_back(rng.Uniform(-0.6, 0.6), rng.Uniform(-0.45, 0.45));
        s.cur.emplace_back(rng.Uniform(-0.6, 0.6), rng.Uniform(-0.45, 0.45));
      }
      const ModelSelection selection = SelectTwoViewModel(e, h, s.ref, s.cur, 0.5 / 500.0, 1.0 / 500.0);
      EXPECT_EQ(selection.model, planar ? TwoViewModel::kHomography : TwoViewModel::kEssential)
          << "trial " << trial << " planar " << planar << " GRIC E " << selection.gric_essential << " H "
          << selection.gric_homography;
    }
  }
}

TEST(PoseEstimatorTest, RecoversTheMotionOfAGeneralScene) {
  GeometryRng rng(34);
  const PoseEstimator posest{PoseEstimatorOptions{}};
  for (int trial = 0; trial < 20; ++trial) {
    TwoViewSceneOptions o;
    o.num_points = 200;
    o.noise_px = 0.5;
    const TwoViewScene s = MakeTwoViewScene(o, &rng);
    Eigen::Matrix3d e;
    ASSERT_TRUE(SolveEssential8pt(s.ref, s.cur, &e));
    Eigen::Matrix3d h;
    ASSERT_TRUE(SolveHomography4pt(s.ref, s.cur, &h));
    for (const bool select : {false, true}) {
      const absl::StatusOr<TwoViewPose> pose =
          select ? posest.FromBest(e, h, s.ref, s.cur) : posest.FromEssential(e, s.ref, s.cur);
      ASSERT_TRUE(pose.ok()) << pose.status();
      EXPECT_EQ(pose->model, TwoViewModel::kEssential);
      EXPECT_LT(RotationAngleDeg(pose->cur_from_ref.rotation, s.cur_from_ref.rotation), 0.5);
      EXPECT_LT(TranslationAngleDeg(pose->cur_from_ref.translation, s.cur_from_ref.translation), 3.0);
      EXPECT_NEAR(pose->cur_from_ref.translation.norm(), 1.0, 1e-12);
      EXPECT_GT(pose->points_ref.size(), 120u);  // ~85% of 200 are within 1 px at 0.5 px noise
      EXPECT_GT(pose->parallax_deg, 1.0);
    }
  }
}

// A planar scene seen from two views: either the right pose, or (when both physically valid
// decompositions put every point in front) the ambiguity reported as such — never a wrong pose.
// Returns how many of `trials` scenes gave a pose.
int CheckPlanarScenes(bool lateral, int trials, uint64_t seed) {
  GeometryRng rng(seed);
  const PoseEstimator posest{PoseEstimatorOptions{}};
  int succeeded = 0;
  for (int trial = 0; trial < trials; ++trial) {
    TwoViewSceneOptions o;
    o.num_points = 150;
    o.noise_px = 0.5;
    o.planar = true;
    o.lateral = lateral;
    const TwoViewScene s = MakeTwoViewScene(o, &rng);
    const Eigen::Matrix3d e = FivePointEssential(s, &rng);
    Eigen::Matrix3d h;
    EXPECT_TRUE(SolveHomography4pt(s.ref, s.cur, &h));
    const absl::StatusOr<TwoViewPose> pose = posest.FromBest(e, h, s.ref, s.cur);
    if (!pose.ok()) {
      EXPECT_EQ(pose.status().code(), absl::StatusCode::kFailedPrecondition) << pose.status();
      EXPECT_NE(pose.status().message().find("ambiguous"), absl::string_view::npos) << pose.status();
      continue;
    }
    ++succeeded;
    EXPECT_EQ(pose->model, TwoViewModel::kHomography);
    EXPECT_LT(RotationAngleDeg(pose->cur_from_ref.rotation, s.cur_from_ref.rotation), 0.5) << trial;
    EXPECT_LT(TranslationAngleDeg(pose->cur_from_ref.translation, s.cur_from_ref.translation), 3.0) << trial;
    EXPECT_LT(std::acos(std::clamp(pose->plane_normal_ref.dot(s.plane_normal_ref), -1.0, 1.0)) * 180 / M_PI, 3.0)
        << trial;
    EXPECT_NEAR(pose->plane_distance, s.plane_distance, 0.05 * s.plane_distance) << trial;
    EXPECT_LT(pose->gric_homography, pose->gric_essential);
  }
  return succeeded;
}

TEST(PoseEstimatorTest, InitialisesAPlanarSceneThroughTheHomography) {
  // Sideways motion: the alternative decomposition's plane misses some of the observed rays.
  const int lateral = CheckPlanarScenes(/*lateral=*/true, 40, 35);
  EXPECT_GE(lateral, 38);
  std::printf("lateral planar scenes initialised: %d of 40\n", lateral);
}

TEST(PoseEstimatorTest, ReportsThePlanarAmbiguityInsteadOfGuessing) {
  // Any motion, forward and backward included: the two-fold ambiguity is common, and reported.
  const int any = CheckPlanarScenes(/*lateral=*/false, 40, 135);
  EXPECT_GE(any, 1);
  std::printf("planar scenes, any motion, initialised: %d of 40 (the rest reported ambiguous)\n", any);
}

TEST(PoseEstimatorTest, RefusesCoplanarPointsForTheEssentialModel) {
  GeometryRng rng(36);
  TwoViewSceneOptions o;
  o.num_points = 100;
  o.noise_px = 0.5;
  o.planar = true;
  const TwoViewScene s = MakeTwoViewScene(o, &rng);
  const absl::StatusOr<TwoViewPose> pose =
      PoseEstimator(PoseEstimatorOptions{}).FromEssential(FivePointEssential(s, &rng), s.ref, s.cur);
  ASSERT_FALSE(pose.ok());
  EXPECT_EQ(pose.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(pose.status().message().find("coplanar"), absl::string_view::npos) << pose.status();
}

// A plane and outliers: the five-point winner is the member of E's two-parameter family on the
// plane that catches the most outliers, so a few of them sit among its inliers off the plane.
// They must not pass for structure: FromEssential refuses, every time, and FromBest falls back
// to the homography or reports the ambiguity; a general scene with as many outliers keeps its E.
TEST(PoseEstimatorTest, OutliersOnAPlaneDoNotPassForStructureOffIt) {
  GeometryRng rng(39);
  PoseEstimatorOptions pose_options;
  const PoseEstimator posest(pose_options);
  RobustEstimationOptions robust;
  robust.hypotheses = 2000;
  int general_posed = 0;
  for (int trial = 0; trial < 32; ++trial) {
    TwoViewSceneOptions o;
    o.num_points = 100;
    // The default inlier threshold is 1 px: 2 and 3 sigma (the options ask for at least 2).
    o.noise_px = trial % 4 < 2 ? 0.5 : 0.33;
    o.planar = trial % 2 == 0;
    TwoViewScene s = MakeTwoViewScene(o, &rng);
    for (size_t i = 0; i < s.cur.size(); i += 2) {  // 50% outliers, anywhere in the current view
      s.cur[i] = Eigen::Vector2d(rng.Uniform(-0.9, 0.9), rng.Uniform(-0.675, 0.675));
    }
    const EssentialEstimator estimator(s.ref, s.cur);
    robust.seed = 100 + trial;
    const auto report = EstimateRobustly(estimator, robust, pose_options.inlier_threshold, {}, 0, 0);
    ASSERT_TRUE(report.ok()) << report.status();
    const absl::StatusOr<TwoViewPose> pose = posest.FromEssential(report->model, s.ref, s.cur);
    if (o.planar) {
      ASSERT_FALSE(pose.ok()) << "trial " << trial << ": a pose from coplanar points, rotation error "
                              << RotationAngleDeg(pose->cur_from_ref.rotation, s.cur_from_ref.rotation) << " deg";
      EXPECT_EQ(pose.status().code(), absl::StatusCode::kFailedPrecondition);
      EXPECT_NE(pose.status().message().find("coplanar"), absl::string_view::npos) << pose.status();
    } else if (pose.ok()) {
      ++general_posed;
      EXPECT_LT(RotationAngleDeg(pose->cur_from_ref.rotation, s.cur_from_ref.rotation), 1.0) << trial;
    }
  }
  EXPECT_GE(general_posed, 13);  // of 16 general scenes
}

TEST(PoseEstimatorTest, RefusesAPureRotation) {
  GeometryRng rng(37);
  TwoViewSceneOptions o;
  o.num_points = 100;
  o.noise_px = 0.5;
  o.baseline = 0.0;
  const TwoViewScene s = MakeTwoViewScene(o, &rng);
  const PoseEstimator posest{PoseEstimatorOptions{}};
  Eigen::Matrix3d h;
  ASSERT_TRUE(SolveHomography4pt(s.ref, s.cur, &h));
  const Eigen::Matrix3d e = FivePointEssential(s, &rng);
  for (const absl::StatusOr<TwoViewPose>& pose :
       {posest.FromEssential(e, s.ref, s.cur), posest.FromHomography(h, s.ref, s.cur),
        posest.FromBest(e, h, s.ref, s.cur)}) {
    ASSERT_FALSE(pose.ok());
    EXPECT_EQ(pose.status().code(), absl::StatusCode::kFailedPrecondition) << pose.status();
    const bool says_why = pose.status().message().find("rotation") != absl::string_view::npos;
    EXPECT_TRUE(says_why) << pose.status();
  }
}

TEST(PoseEstimatorTest, RefusesDegenerateCorrespondencesWithTheirField) {
  GeometryRng rng(38);
  TwoViewSceneOptions o;
  o.num_points = 60;
  const TwoViewScene s = MakeTwoViewScene(o, &rng);
  const Eigen::Matrix3d e = EssentialFromRelativePose(s.cur_from_ref);
  const PoseEstimator posest{PoseEstimatorOptions{}};

  auto few = posest.FromEssential(e, std::span(s.ref).first(4), std::span(s.cur).first(4));
  EXPECT_EQ(few.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ErrorField(few.status()), "correspondences");

  std::vector<Eigen::Vector2d> ref = s.ref, cur = s.cur;
  ref[7].x() = std::numeric_limits<double>::quiet_NaN();
  auto nan = posest.FromEssential(e, ref, cur);
  EXPECT_EQ(nan.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ErrorField(nan.status()), "correspondences.ref[7]");

  ref = s.ref;
  cur = s.cur;
  cur[3].y() = std::numeric_limits<double>::infinity();
  EXPECT_EQ(ErrorField(posest.FromHomography(Eigen::Matrix3d::Identity(), ref, cur).status()),
            "correspondences.cur[3]");

  std::vector<Eigen::Vector2d> dup_ref, dup_cur;
  for (int i = 0; i < 60; ++i) {
    dup_ref.push_back(s.ref[i % 3]);
    dup_cur.push_back(s.cur[i % 3]);
  }
  auto dup = posest.FromEssential(e, dup_ref, dup_cur);
  EXPECT_EQ(dup.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(dup.status().message().find("distinct"), absl::string_view::npos);

  std::vector<Eigen::Vector2d> line_ref, line_cur;
  for (int i = 0; i < 60; ++i) {
    line_ref.emplace_back(-0.3 + 0.01 * i, 0.1 - 0.005 * i);
    line_cur.emplace_back(-0.2 + 0.01 * i, 0.12 - 0.005 * i);
  }
  auto line = posest.FromBest(e, Eigen::Matrix3d::Identity(), line_ref, line_cur);
  EXPECT_EQ(line.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(line.status().message().find("collinear"), absl::string_view::npos);

  Eigen::Matrix3d bad = e;
  bad(1, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(ErrorField(posest.FromEssential(bad, s.ref, s.cur).status()), "essential");
  EXPECT_EQ(ErrorField(posest.FromEssential(Eigen::Matrix3d::Identity(), s.ref, s.cur).status()), "essential");
  EXPECT_EQ(ErrorField(posest.FromHomography(Eigen::Matrix3d::Zero(), s.ref, s.cur).status()), "homography");
}

TEST(PoseEstimatorTest, IsDeterministic) {
  GeometryRng rng(39);
  TwoViewSceneOptions o;
  o.num_points = 100;
  o.noise_px = 1.0;
  const TwoViewScene s = MakeTwoViewScene(o, &rng);
  Eigen::Matrix3d e, h;
  ASSERT_TRUE(SolveEssential8pt(s.ref, s.cur, &e));
  ASSERT_TRUE(SolveHomography4pt(s.ref, s.cur, &h));
  const PoseEstimator posest{PoseEstimatorOptions{}};
  const auto a = posest.FromBest(e, h, s.ref, s.cur);
  const auto b = posest.FromBest(e, h, s.ref, s.cur);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->cur_from_ref.rotation.coeffs(), b->cur_from_ref.rotation.coeffs());
  EXPECT_EQ(a->cur_from_ref.translation, b->cur_from_ref.translation);
  EXPECT_EQ(a->point_indices, b->point_indices);
}

TEST(PoseEstimatorOptionsTest, CheckNamesTheBadField) {
  PoseEstimatorOptions o;
  EXPECT_TRUE(o.Check().ok());
  o.inlier_threshold = 0.0;
  EXPECT_EQ(ErrorField(o.Check()), "pose_estimator.inlier_threshold");
  o = PoseEstimatorOptions{};
  o.max_ambiguity = 1.0;
  EXPECT_EQ(ErrorField(o.Check()), "pose_estimator.max_ambiguity");
}

}  // namespace
}  // namespace marrt
