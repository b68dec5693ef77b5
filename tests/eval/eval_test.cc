// Pins the evaluator: Umeyama recovers known similarities and rejects degenerate sets, timestamp
// association honours its tolerance and uses each pose once, and the trajectory report measures
// what it claims (ATE at the noise level of an aligned copy, tracked fraction, RPE, JSON).
#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "server/core/util/rigid3.h"
#include "server/core/util/trajectory_io.h"
#include "tools/eval/alignment.h"
#include "tools/eval/association.h"
#include "tools/eval/trajectory_metrics.h"

namespace marrt::eval {
namespace {

using ::testing::HasSubstr;

constexpr double kPi = 3.14159265358979323846;

// Platform-stable random numbers: std::mt19937_64 is specified exactly, std distributions are not.
class Rng {
 public:
  explicit Rng(uint64_t seed) : engine_(seed) {}
  double Uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }  // [0, 1)
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  double Normal() {                     // Box-Muller
    const double u1 = 1.0 - Uniform();  // (0, 1]
    const double u2 = Uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
  }
  Eigen::Vector3d UniformVector(double half_extent) {
    return {Uniform(-half_extent, half_extent), Uniform(-half_extent, half_extent), Uniform(-half_extent, half_extent)};
  }
  Eigen::Vector3d NormalVector(double sigma) { return sigma * Eigen::Vector3d(Normal(), Normal(), Normal()); }

 private:
  std::mt19937_64 engine_;
};

Sim3d KnownSim3(double scale) {
  Sim3d s;
  s.scale = scale;
  s.rotation = Eigen::AngleAxisd(1.1, Eigen::Vector3d(0.3, -0.8, 0.5).normalized()).toRotationMatrix();
  s.translation = Eigen::Vector3d(4.0, -2.5, 7.25);
  return s;
}

std::vector<Eigen::Vector3d> RandomPoints(Rng& rng, int n) {
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < n; ++i) points.push_back(rng.UniformVector(5.0));
  return points;
}

std::vector<Eigen::Vector3d> Transformed(const Sim3d& dst_from_src, const std::vector<Eigen::Vector3d>& src) {
  std::vector<Eigen::Vector3d> dst;
  for (const auto& p : src) dst.push_back(dst_from_src * p);
  return dst;
}

double RotationErrorDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle() * 180.0 / kPi;
}

TEST(UmeyamaAlign, RecoversAKnownSim3Exactly) {
  Rng rng(1);
  const std::vector<Eigen::Vector3d> src = RandomPoints(rng, 20);
  const Sim3d truth = KnownSim3(2.5);
  absl::StatusOr<Sim3d> est = UmeyamaAlign(src, Transformed(truth, src), /*estimate_scale=*/true);
  ASSERT_TRUE(est.ok()) << est.status();
  EXPECT_NEAR(est->scale, 2.5, 1e-12);
  EXPECT_LT((est->rotation - truth.rotation).norm(), 1e-12);
  EXPECT_LT((est->translation - truth.translation).norm(), 1e-11);
  EXPECT_NEAR(est->rotation.determinant(), 1.0, 1e-12);
}

TEST(UmeyamaAlign, RecoversAnSe3WhenScaleIsDisabled) {
  Rng rng(2);
  const std::vector<Eigen::Vector3d> src = RandomPoints(rng, 10);
  const Sim3d truth = KnownSim3(1.0);
  absl::StatusOr<Sim3d> est = UmeyamaAlign(src, Transformed(truth, src), /*estimate_scale=*/false);
  ASSERT_TRUE(est.ok()) << est.status();
  EXPECT_EQ(est->scale, 1.0);
  EXPECT_LT((est->rotation - truth.rotation).norm(), 1e-12);
  EXPECT_LT((est->translation - truth.translation).norm(), 1e-11);
}

TEST(UmeyamaAlign, KeepsUnitScaleWhenDisabledEvenIfTheDataAreScaled) {
  Rng rng(3);
  const std::vector<Eigen::Vector3d> src = RandomPoints(rng, 10);
  const Sim3d truth = KnownSim3(2.5);
  absl::StatusOr<Sim3d> est = UmeyamaAlign(src, Transformed(truth, src), /*estimate_scale=*/false);
  ASSERT_TRUE(est.ok()) << est.status();
  EXPECT_EQ(est->scale, 1.0);
  // The best rotation does not depend on the scale; the translation then absorbs the centroids.
  EXPECT_LT((est->rotation - truth.rotation).norm(), 1e-12);
}

TEST(UmeyamaAlign, ReturnsAProperRotationForAMirroredSet) {
  Rng rng(4);
  const std::vector<Eigen::Vector3d> src = RandomPoints(rng, 12);
  std::vector<Eigen::Vector3d> mirrored;
  for (const auto& p : src) mirrored.push_back(Eigen::Vector3d(-p.x(), p.y(), p.z()));
  absl::StatusOr<Sim3d> est = UmeyamaAlign(src, mirrored, /*estimate_scale=*/true);
  ASSERT_TRUE(est.ok()) << est.status();
  EXPECT_NEAR(est->rotation.determinant(), 1.0, 1e-12);
  EXPECT_LT((est->rotation.transpose() * est->rotation - Eigen::Matrix3d::Identity()).norm(), 1e-12);
}

TEST(UmeyamaAlign, StaysWithinToleranceOnNoisyPoints) {
  Rng rng(5);
  const std::vector<Eigen::Vector3d> src = RandomPoints(rng, 200);
  const Sim3d truth = KnownSim3(2.5);
  std::vector<Eigen::Vector3d> dst = Transformed(truth, src);
  for (auto& p : dst) p += rng.NormalVector(0.01);  // 1 cm on a 25 m cloud
  absl::StatusOr<Sim3d> est = UmeyamaAlign(src, dst, /*estimate_scale=*/true);
  ASSERT_TRUE(est.ok()) << est.status();
  EXPECT_NEAR(est->scale, 2.5, 1e-3);
  EXPECT_LT(RotationErrorDeg(est->rotation, truth.rotation), 0.05);
  EXPECT_LT((est->translation - truth.translation).norm(), 0.01);
}

TEST(UmeyamaAlign, RejectsTooFewPoints) {
  const std::vector<Eigen::Vector3d> two = {{0, 0, 0}, {1, 0, 0}};
  absl::StatusOr<Sim3d> est = UmeyamaAlign(two, two, true);
  ASSERT_FALSE(est.ok());
  EXPECT_EQ(est.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(est.status().message(), HasSubstr("at least 3"));
}

TEST(UmeyamaAlign, RejectsSetsOfDifferentSize) {
  Rng rng(6);
  absl::StatusOr<Sim3d> est = UmeyamaAlign(RandomPoints(rng, 5), RandomPoints(rng, 6), true);
  ASSERT_FALSE(est.ok());
  EXPECT_THAT(est.status().message(), HasSubstr("dst has 6"));
}

TEST(UmeyamaAlign, RejectsCollinearPoints) {
  const Eigen::Vector3d dir = Eigen::Vector3d(0.2, 0.7, -0.4).normalized();
  std::vector<Eigen::Vector3d> line;
  for (int i = 0; i < 10; ++i) line.push_back(Eigen::Vector3d(1, 2, 3) + 0.37 * i * dir);
  Rng rng(7);
  absl::StatusOr<Sim3d> est = UmeyamaAlign(line, RandomPoints(rng, 10), true);
  ASSERT_FALSE(est.ok());
  EXPECT_THAT(est.status().message(), HasSubstr("src points are collinear"));
  est = UmeyamaAlign(RandomPoints(rng, 10), line, false);
  ASSERT_FALSE(est.ok());
  EXPECT_THAT(est.status().message(), HasSubstr("dst points are collinear"));
}

TEST(UmeyamaAlign, RejectsCoincidentPoints) {
  const std::vector<Eigen::Vector3d> same(5, Eigen::Vector3d(100.0, -3.0, 2.0));
  Rng rng(8);
  absl::StatusOr<Sim3d> est = UmeyamaAlign(same, RandomPoints(rng, 5), true);
  ASSERT_FALSE(est.ok());
  EXPECT_THAT(est.status().message(), HasSubstr("src points coincide"));
}

TEST(UmeyamaAlign, RejectsNonFiniteInputNamingThePoint) {
  Rng rng(9);
  std::vector<Eigen::Vector3d> src = RandomPoints(rng, 5);
  std::vector<Eigen::Vector3d> dst = src;
  dst[3].y() = std::nan("");
  absl::StatusOr<Sim3d> est = UmeyamaAlign(src, dst, true);
  ASSERT_FALSE(est.ok());
  EXPECT_THAT(est.status().message(), HasSubstr("dst[3] is not finite"));
  src[1].x() = INFINITY;
  est = UmeyamaAlign(src, src, true);
  ASSERT_FALSE(est.ok());
  EXPECT_THAT(est.status().message(), HasSubstr("src[1] is not finite"));
}

TEST(UmeyamaAlign, AlignsCollinearPointsWhenANonUniqueRotationIsAllowed) {
  const Eigen::Vector3d dir = Eigen::Vector3d(0.2, 0.7, -0.4).normalized();
  std::vector<Eigen::Vector3d> line;
  for (int i = 0; i < 10; ++i) line.push_back(Eigen::Vector3d(1, 2, 3) + 0.37 * i * dir);
  const Sim3d truth = KnownSim3(2.5);
  UmeyamaOptions options;
  options.allow_non_unique_rotation = true;
  absl::StatusOr<Sim3d> est = UmeyamaAlign(line, Transformed(truth, line), options);
  ASSERT_TRUE(est.ok()) << est.status();
  EXPECT_NEAR(est->scale, 2.5, 1e-12);
  EXPECT_NEAR(est->rotation.determinant(), 1.0, 1e-12);
  for (const auto& p : line) EXPECT_LT(((*est) * p - truth * p).norm(), 1e-11);
}

// ---- association ----

Trajectory AtTimes(const std::vector<double>& times) {
  Trajectory t;
  for (double s : times) t.push_back({s, Rigid3d()});
  return t;
}

TEST(AssociateByTimestamp, MatchesNearestWithinTheTolerance) {
  const Trajectory gt = AtTimes({0.0, 0.1, 0.2, 0.3});
  const Trajectory est = AtTimes({0.003, 0.195, 0.32});  // 3 ms, 5 ms, 20 ms off
  absl::StatusOr<std::vector<TimeMatch>> m = AssociateByTimestamp(gt, est, 0.01);
  ASSERT_TRUE(m.ok()) << m.status();
  ASSERT_EQ(m->size(), 2u);
  EXPECT_EQ((*m)[0].gt_index, 0u);
  EXPECT_EQ((*m)[0].est_index, 0u);
  EXPECT_EQ((*m)[1].gt_index, 2u);
  EXPECT_EQ((*m)[1].est_index, 1u);
  // A looser tolerance takes the 20 ms pair too.
  m = AssociateByTimestamp(gt, est, 0.025);
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->size(), 3u);
}

TEST(AssociateByTimestamp, UsesEachGroundTruthPoseOnce) {
  const Trajectory gt = AtTimes({1.0, 2.0});
  const Trajectory est = AtTimes({1.004, 0.998, 1.006});  // all near gt 1.0; 0.998 is nearest
  absl::StatusOr<std::vector<TimeMatch>> m = AssociateByTimestamp(gt, est, 0.01);
  ASSERT_TRUE(m.ok());
  ASSERT_EQ(m->size(), 1u);
  EXPECT_EQ((*m)[0].gt_index, 0u);
  EXPECT_EQ((*m)[0].est_index, 1u);
}

TEST(AssociateByTimestamp, HandlesUnsortedInputAndReturnsMatchesInTimeOrder) {
  const Trajectory gt = AtTimes({0.2, 0.0, 0.1});
  const Trajectory est = AtTimes({0.1, 0.2, 0.0});
  absl::StatusOr<std::vector<TimeMatch>> m = AssociateByTimestamp(gt, est, 0.001);
  ASSERT_TRUE(m.ok());
  ASSERT_EQ(m->size(), 3u);
  EXPECT_EQ((*m)[0].gt_index, 1u);
  EXPECT_EQ((*m)[0].est_index, 2u);
  EXPECT_EQ((*m)[2].gt_index, 0u);
  EXPECT_EQ((*m)[2].est_index, 1u);
}

TEST(AssociateByTimestamp, RejectsANegativeTolerance) {
  absl::StatusOr<std::vector<TimeMatch>> m = AssociateByTimestamp(AtTimes({0.0}), AtTimes({0.0}), -1.0);
  ASSERT_FALSE(m.ok());
  EXPECT_THAT(m.status().message(), HasSubstr("max_time_diff_s"));
}

// ---- trajectory report ----

// A hand-held-like ground truth: a loop with height and heading changes, 30 Hz.
Trajectory GroundTruth(int frames) {
  Trajectory gt;
  for (int i = 0; i < frames; ++i) {
    const double a = 2.0 * kPi * i / frames;
    const Eigen::Vector3d centre(2.0 * std::cos(a), 0.5 * std::sin(2.0 * a), 3.0 * std::sin(a));
    const Eigen::Quaterniond world_from_cam_rotation(
        Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()) *
        Eigen::AngleAxisd(0.2 * std::sin(3.0 * a), Eigen::Vector3d::UnitX()));
    gt.push_back({100.0 + i / 30.0, Rigid3d(world_from_cam_rotation, centre)});
  }
  return gt;
}

// The estimate a monocular SfM would give: gt expressed in another world frame and scale,
// est_world_from_gt_world = `s`, plus centre noise and timestamp jitter below the tolerance.
Trajectory EstimateOf(const Trajectory& gt, const Sim3d& est_from_gt, double centre_noise_gt_units, Rng& rng) {
  Trajectory est;
  const Eigen::Quaterniond r(est_from_gt.rotation);
  for (const StampedPose& p : gt) {
    const Eigen::Vector3d centre = p.world_from_cam.translation + rng.NormalVector(centre_noise_gt_units);
    est.push_back(
        {p.timestamp_s + rng.Uniform(-0.004, 0.004), Rigid3d(r * p.world_from_cam.rotation, est_from_gt * centre)});
  }
  return est;
}

TEST(EvaluateTrajectory, IdenticalTrajectoriesHaveZeroError) {
  const Trajectory gt = GroundTruth(90);
  absl::StatusOr<TrajectoryReport> r = EvaluateTrajectory(gt, gt);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->matched, 90);
  EXPECT_DOUBLE_EQ(r->tracked_fraction, 1.0);
  EXPECT_LT(r->ate_sim3.rmse, 1e-12);
  EXPECT_LT(r->ate_se3.max, 1e-12);
  EXPECT_NEAR(r->sim3_scale, 1.0, 1e-12);
  EXPECT_EQ(r->rpe_pairs, 89);
  EXPECT_LT(r->rpe_translation_rmse, 1e-12);
  EXPECT_LT(r->rpe_rotation_rmse_deg, 1e-5);
  EXPECT_EQ(r->note, "");
}

TEST(EvaluateTrajectory, AteOfAnAlignedNoisyCopyIsAtTheNoiseLevel) {
  Rng rng(10);
  const Trajectory gt = GroundTruth(300);
  const double sigma = 0.002;  // per axis, gt units
  const Sim3d est_from_gt = KnownSim3(2.5);
  absl::StatusOr<TrajectoryReport> r = EvaluateTrajectory(gt, EstimateOf(gt, est_from_gt, sigma, rng));
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->matched, 300);
  // The 3-D error of isotropic noise has RMS sigma * sqrt(3).
  EXPECT_NEAR(r->ate_sim3.rmse, sigma * std::sqrt(3.0), 0.2 * sigma * std::sqrt(3.0));
  EXPECT_LT(r->ate_sim3.median, r->ate_sim3.rmse);
  EXPECT_GT(r->ate_sim3.max, r->ate_sim3.rmse);
  EXPECT_NEAR(r->sim3_scale, 1.0 / 2.5, 1e-3);
  // Rigid alignment cannot undo the factor 2.5: the error is of the order of the path itself.
  EXPECT_GT(r->ate_se3.rmse, 1.0);
  // The path is an ellipse-like loop, about 2 pi sqrt((2^2 + 3^2) / 2) ~ 16 m.
  EXPECT_NEAR(r->path_length, 16.0, 1.0);
  EXPECT_NEAR(r->ate_sim3_percent_of_path, 100.0 * r->ate_sim3.rmse / r->path_length, 1e-12);
  // Consecutive relative motions carry two centre noises: RMS sigma * sqrt(6).
  EXPECT_EQ(r->rpe_pairs, 299);
  EXPECT_NEAR(r->rpe_translation_rmse, sigma * std::sqrt(6.0), 0.25 * sigma * std::sqrt(6.0));
  EXPECT_LT(r->rpe_rotation_rmse_deg, 1e-6);  // orientations carry no noise
}

TEST(EvaluateTrajectory, MissingFramesReduceTheTrackedFraction) {
  Rng rng(11);
  const Trajectory gt = GroundTruth(100);
  const Trajectory full = EstimateOf(gt, KnownSim3(0.5), 0.0, rng);
  Trajectory est;
  for (size_t i = 0; i < full.size(); ++i) {
    if (i % 4 != 3) est.push_back(full[i]);  // lose every fourth frame
  }
  absl::StatusOr<TrajectoryReport> r = EvaluateTrajectory(gt, est);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->gt_frames, 100);
  EXPECT_EQ(r->est_frames, 75);
  EXPECT_EQ(r->matched, 75);
  EXPECT_DOUBLE_EQ(r->tracked_fraction, 0.75);
  EXPECT_LT(r->ate_sim3.rmse, 1e-9);
  // Pairs (i, i+1) count only where neither frame was lost: (4k, 4k+1) and (4k+1, 4k+2) for
  // each of the 25 groups of four; no pair bridges a lost frame.
  EXPECT_EQ(r->rpe_pairs, 50);
  EXPECT_LT(r->rpe_translation_rmse, 1e-9);
}

TEST(EvaluateTrajectory, RpeDeltaStepsOverFrames) {
  const Trajectory gt = GroundTruth(50);
  TrajectoryEvalOptions options;
  options.rpe_delta = 5;
  absl::StatusOr<TrajectoryReport> r = EvaluateTrajectory(gt, gt, options);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->rpe_delta, 5);
  EXPECT_EQ(r->rpe_pairs, 45);
}

TEST(EvaluateTrajectory, AssociationRespectsMaxTimeDiff) {
  const Trajectory gt = GroundTruth(60);
  Trajectory late = gt;
  for (auto& p : late) p.timestamp_s += 0.015;  // 15 ms late, frames 33 ms apart
  absl::StatusOr<TrajectoryReport> r = EvaluateTrajectory(gt, late);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->matched, 0);
  EXPECT_EQ(r->tracked_fraction, 0.0);
  EXPECT_TRUE(std::isnan(r->ate_sim3.rmse));
  EXPECT_THAT(r->note, HasSubstr("only 0 of 60 estimated poses lie within max_time_diff_s=0.01"));

  TrajectoryEvalOptions loose;
  loose.max_time_diff_s = 0.02;
  r = EvaluateTrajectory(gt, late, loose);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->matched, 60);
  EXPECT_LT(r->ate_sim3.rmse, 1e-12);
}

TEST(EvaluateTrajectory, AWrongTimeBaseIsPointedOut) {
  const Trajectory gt = GroundTruth(90);  // 30 Hz
  Trajectory est = gt;
  for (size_t i = 0; i < est.size(); ++i) est[i].timestamp_s = 100.0 + i / 10.0;  // read at 10 Hz
  absl::StatusOr<TrajectoryReport> r = EvaluateTrajectory(gt, est);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->matched, 30);  // every third estimate lands on a ground-truth time
  EXPECT_THAT(r->note, HasSubstr("only 30 of 90 estimated poses"));
  EXPECT_THAT(r->note, HasSubstr("check the time base"));
}

TEST(EvaluateTrajectory, AnEmptyEstimateGivesAReportThatSaysSo) {
  absl::StatusOr<TrajectoryReport> r = EvaluateTrajectory(GroundTruth(30), Trajectory{});
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->gt_frames, 30);
  EXPECT_EQ(r->est_frames, 0);
  EXPECT_EQ(r->matched, 0);
  EXPECT_EQ(r->tracked_fraction, 0.0);
  EXPECT_TRUE(std::isnan(r->ate_sim3.rmse));
  EXPECT_TRUE(std::isnan(r->rpe_rotation_rmse_deg));
  EXPECT_THAT(r->note, HasSubstr("no poses"));
  const std::string json = ToJson(*r);
  EXPECT_THAT(json, HasSubstr("\"tracked_fraction\": 0"));
  EXPECT_THAT(json, HasSubstr("\"ate_sim3_rmse\": null"));
}

TEST(EvaluateTrajectory, TooFewMatchesForAlignmentAreANoteNotAnError) {
  const Trajectory gt = GroundTruth(30);
  absl::StatusOr<TrajectoryReport> r = EvaluateTrajectory(gt, Trajectory(gt.begin(), gt.begin() + 2));
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->matched, 2);
  EXPECT_TRUE(std::isnan(r->ate_sim3.rmse));
  EXPECT_THAT(r->note, HasSubstr("at least 3"));
  EXPECT_EQ(r->rpe_pairs, 1);
}

TEST(EvaluateTrajectory, AStraightPathStillHasAnAte) {
  Trajectory gt, est;
  for (int i = 0; i < 20; ++i) {
    gt.push_back({i * 0.1, Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, 1.2 * i))});
    est.push_back({i * 0.1, Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.3 * i, 0, 0))});
  }
  absl::StatusOr<TrajectoryReport> r = EvaluateTrajectory(gt, est);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_LT(r->ate_sim3.rmse, 1e-9);
  EXPECT_NEAR(r->sim3_scale, 4.0, 1e-9);
  EXPECT_NEAR(r->path_length, 1.2 * 19, 1e-9);
}

TEST(EvaluateTrajectory, RejectsAnEmptyGroundTruthAndBadOptions) {
  absl::StatusOr<TrajectoryReport> r = EvaluateTrajectory(Trajectory{}, GroundTruth(5));
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(r.status().message(), HasSubstr("ground-truth"));
  TrajectoryEvalOptions options;
  options.rpe_delta = 0;
  EXPECT_THAT(options.Check().message(), HasSubstr("rpe_delta"));
  options = {};
  options.max_time_diff_s = -0.1;
  EXPECT_THAT(options.Check().message(), HasSubstr("max_time_diff_s"));
  r = EvaluateTrajectory(GroundTruth(5), GroundTruth(5), options);
  EXPECT_FALSE(r.ok());
}

TEST(ToJson, WritesEveryKeyAsOneFlatObjectWithFiniteNumbersOrNull) {
  Rng rng(12);
  const Trajectory gt = GroundTruth(40);
  absl::StatusOr<TrajectoryReport> r = EvaluateTrajectory(gt, EstimateOf(gt, KnownSim3(2.0), 0.001, rng));
  ASSERT_TRUE(r.ok());
  r->note = "quote \" and backslash \\";
  r->rpe_rotation_rmse_deg = std::nan("");
  const std::string json = ToJson(*r);
  EXPECT_EQ(json.front(), '{');
  EXPECT_EQ(json.back(), '}');
  EXPECT_EQ(json.find('{', 1), std::string::npos);  // flat: no nested objects or arrays
  EXPECT_EQ(json.find('['), std::string::npos);
  for (const char* key :
       {"gt_frames", "est_frames", "matched", "tracked_fraction", "ate_sim3_rmse", "ate_sim3_median", "ate_sim3_max",
        "ate_se3_rmse", "ate_se3_median", "ate_se3_max", "sim3_scale", "path_length", "ate_sim3_percent_of_path",
        "rpe_delta", "rpe_pairs", "rpe_translation_rmse", "rpe_rotation_rmse_deg", "max_time_diff_s", "note"}) {
    EXPECT_THAT(json, HasSubstr(std::string("\"") + key + "\": ")) << key;
  }
  EXPECT_THAT(json, HasSubstr("\"gt_frames\": 40"));
  EXPECT_THAT(json, HasSubstr("\"rpe_rotation_rmse_deg\": null"));
  EXPECT_THAT(json, HasSubstr(R"("note": "quote \" and backslash \\")"));
  EXPECT_EQ(json.find("nan"), std::string::npos);
  EXPECT_EQ(json.find("inf"), std::string::npos);
}

}  // namespace
}  // namespace marrt::eval
