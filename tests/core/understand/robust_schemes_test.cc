// The robust schemes (thesis 4.4.5, appendix D) on a toy estimator with exact ground truth — a
// 2-D line through points with known inliers and outliers: depth-first RANSAC, Preemptive RANSAC
// with Nistér's function, BRUMA's schedules, breadth-first and the time budget all find the line
// and its inliers; the preemptive schemes make exactly the tests the schedule accounts for
// (counted inside the estimator), tables D.1–D.3 included; a seed fixes the result; bad input is
// a Status and degenerate data a failed report, never a crash.
#include <chrono>
#include <cmath>
#include <limits>
#include <set>
#include <span>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include "server/core/understand/hypothesis_evaluator.h"
#include "server/core/understand/preemption_schedule.h"
#include "server/core/understand/preemptive_ransac.h"
#include "server/core/understand/randomizer.h"
#include "server/core/understand/ransac.h"
#include "server/core/understand/sampler.h"
#include "server/core/understand/valen_sampler.h"
#include "server/core/util/field_error.h"

namespace marrt {
namespace {

constexpr double kThreshold = 0.05;  // residual units: distance to the line
constexpr double kNoise = 0.01;

// a·x + b·y + c = 0 with a² + b² = 1, from two points; counts its residual evaluations.
struct LineEstimator {
  using Model = Eigen::Vector3d;
  static constexpr int kMinSampleSize = 2;

  std::vector<Eigen::Vector2d> points;
  mutable int64_t residual_calls = 0;

  int NumObservations() const { return static_cast<int>(points.size()); }

  void Estimate(std::span<const int> sample, std::vector<Model>* models) const {
    const Eigen::Vector2d& p = points[sample[0]];
    const Eigen::Vector2d& q = points[sample[1]];
    if (!p.allFinite() || !q.allFinite() || (q - p).norm() < 1e-12) return;  // degenerate
    const Eigen::Vector2d n = Eigen::Vector2d(p.y() - q.y(), q.x() - p.x()).normalized();
    models->push_back(Model(n.x(), n.y(), -n.dot(p)));
  }

  double SquaredResidual(const Model& m, int i) const {
    ++residual_calls;
    const double r = m.x() * points[i].x() + m.y() * points[i].y() + m.z();
    return r * r;
  }
};
static_assert(RobustEstimator<LineEstimator> && !RefinableEstimator<LineEstimator>);

// The same with total-least-squares refinement on the inliers.
struct RefinableLineEstimator : LineEstimator {
  bool Refine(std::span<const int> inliers, Model* model) const {
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (int i : inliers) mean += points[i];
    mean /= static_cast<double>(inliers.size());
    Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
    for (int i : inliers) scatter += (points[i] - mean) * (points[i] - mean).transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(scatter);
    const Eigen::Vector2d n = eig.eigenvectors().col(0);
    *model = Model(n.x(), n.y(), -n.dot(mean));
    return true;
  }
};
static_assert(RefinableEstimator<RefinableLineEstimator>);

// Two generators for VALEN nodes: 0 is the two-point line, 1 a least-squares line on three.
struct TwoGeneratorLineEstimator : LineEstimator {
  using LineEstimator::Estimate;
  mutable int64_t calls_by_generator[2] = {0, 0};
  void Estimate(std::span<const int> sample, int generator, std::vector<Model>* models) const {
    ++calls_by_generator[generator];
    if (generator == 0) return LineEstimator::Estimate(sample, models);
    RefinableLineEstimator fit;
    for (int i : sample) fit.points.push_back(points[i]);
    if (!fit.points[0].allFinite() || !fit.points[1].allFinite() || !fit.points[2].allFinite()) return;
    Model m;
    fit.Refine(std::vector<int>{0, 1, 2}, &m);
    models->push_back(m);
  }
};
static_assert(MultiGeneratorEstimator<TwoGeneratorLineEstimator>);

// Spins `micros` per residual, so a time budget runs out at a known pace.
struct SlowLineEstimator : LineEstimator {
  double SquaredResidual(const Model& m, int i) const {
    const auto end = std::chrono::steady_clock::now() + std::chrono::microseconds(20);
    while (std::chrono::steady_clock::now() < end) {
    }
    return LineEstimator::SquaredResidual(m, i);
  }
};

const Eigen::Vector3d kTrueLine = Eigen::Vector3d(0.5, -1.0, 1.0) / std::sqrt(1.25);  // y = 0.5·x + 1

struct LineScene {
  std::vector<Eigen::Vector2d> points;
  std::set<int> inliers;  // within the threshold of the true line
};

// Inliers on the true line with Gaussian noise along its normal, outliers uniform in the square.
LineScene MakeLineScene(int n, double inlier_fraction, uint64_t seed) {
  Randomizer rng(seed);
  LineScene scene;
  const Eigen::Vector2d normal = kTrueLine.head<2>();
  for (int i = 0; i < n; ++i) {
    Eigen::Vector2d p;
    if (rng.UniformDouble() < inlier_fraction) {
      const double x = -10 + 20 * rng.UniformDouble();
      const double u1 = std::max(rng.UniformDouble(), 1e-300), u2 = rng.UniformDouble();
      const double noise = kNoise * std::sqrt(-2 * std::log(u1)) * std::cos(2 * M_PI * u2);
      p = Eigen::Vector2d(x, 0.5 * x + 1) + noise * normal;
    } else {
      p = Eigen::Vector2d(-10 + 20 * rng.UniformDouble(), -10 + 20 * rng.UniformDouble());
    }
    if (std::abs(kTrueLine.head<2>().dot(p) + kTrueLine.z()) <= kThreshold) scene.inliers.insert(i);
    scene.points.push_back(p);
  }
  return scene;
}

template <typename Estimator>
Estimator MakeEstimator(const LineScene& scene) {
  Estimator e;
  e.points = scene.points;
  return e;
}

int SymmetricDifference(const std::vector<int>& found, const std::set<int>& truth) {
  const std::set<int> f(found.begin(), found.end());
  int d = 0;
  for (int i : f) d += !truth.count(i);
  for (int i : truth) d += !f.count(i);
  return d;
}

// The model is the true line up to sign.
void ExpectTrueLine(const Eigen::Vector3d& m) {
  const double sign = m.head<2>().dot(kTrueLine.head<2>()) < 0 ? -1.0 : 1.0;
  EXPECT_NEAR((sign * m - kTrueLine).norm(), 0.0, 5e-3) << m.transpose();
}

RobustOptions Robust(CostFunction cost = CostFunction::kMsac) {
  RobustOptions options;
  options.evaluator.cost = cost;
  options.evaluator.inlier_threshold = kThreshold;
  options.seed = 17;
  return options;
}

PreemptiveRansacOptions Preemptive(const PreemptionOptions& preemption, int m = 500) {
  PreemptiveRansacOptions options;
  options.robust = Robust();
  options.preemption = preemption;
  options.num_hypotheses = m;
  return options;
}

// Every residual the run evaluated is accounted for: the scoring tests and the winner's.
template <typename Report>
void ExpectExactAccounting(const Report& report, int64_t residual_calls, int n) {
  EXPECT_EQ(residual_calls, report.tests + report.final_tests);
  int64_t sum = 0;
  int consumed = 0;
  for (const PreemptionStep& row : report.step_log) {
    sum += row.tests;
    consumed += row.block_size;
    EXPECT_EQ(row.consumed_observations, consumed);
    EXPECT_EQ(row.tests, static_cast<int64_t>(row.block_size) * row.hypotheses);
  }
  if (!report.step_log.empty()) {
    EXPECT_EQ(sum, report.tests);
    EXPECT_EQ(report.consumed_observations, consumed);
    EXPECT_EQ(report.hypotheses_left, report.step_log.back().hypotheses);
  }
  EXPECT_EQ(report.consumed_observations + report.untested_observations, n);
}

struct NamedScheme {
  std::string name;
  PreemptionOptions preemption;
  CostFunction cost = CostFunction::kMsac;
};

class PreemptiveSchemes : public ::testing::TestWithParam<NamedScheme> {};

TEST_P(PreemptiveSchemes, FindTheLineAndItsInliersWithExactAccounting) {
  const LineScene scene = MakeLineScene(2000, 0.6, 1);
  const RefinableLineEstimator estimator = MakeEstimator<RefinableLineEstimator>(scene);
  PreemptiveRansacOptions options = Preemptive(GetParam().preemption);
  options.robust.evaluator.cost = GetParam().cost;
  auto report = PreemptiveRansac<RefinableLineEstimator>(options).Estimate(estimator);
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_TRUE(report->success) << report->reason;
  ExpectTrueLine(report->model);
  EXPECT_LE(SymmetricDifference(report->inliers, scene.inliers), 2);
  EXPECT_EQ(report->hypotheses_generated, 500);
  EXPECT_EQ(report->samples, 500);
  ExpectExactAccounting(*report, estimator.residual_calls, 2000);
  const auto plan = ComputePreemptionSchedule(2000, 500, options.preemption);
  ASSERT_TRUE(plan.ok());
  EXPECT_EQ(report->step_log, plan->steps);
  EXPECT_EQ(report->tests, plan->total_tests);
  EXPECT_EQ(report->untested_observations, plan->untested_observations);
}

INSTANTIATE_TEST_SUITE_P(
    AllSchedules, PreemptiveSchemes,
    ::testing::Values(NamedScheme{"Nister", NisterPreemption(100)}, NamedScheme{"BrumaFixed222", NisterPreemption(222)},
                      NamedScheme{"BrumaPerStep", BrumaPreemption({64, 70, 72, 80, 96, 192, 320, 1106})},
                      NamedScheme{"BrumaCoverAll", BrumaCoverAllPreemption()},
                      NamedScheme{"BrumaRejection07", BrumaPreemption({50}, 0.7)},
                      NamedScheme{"BreadthFirst", BreadthFirstPreemption()},
                      NamedScheme{"NisterInlierCount", NisterPreemption(100), CostFunction::kInlierCount},
                      NamedScheme{"NisterCauchy", NisterPreemption(100), CostFunction::kCauchy}),
    [](const auto& test) { return test.param.name; });

struct ThesisTable {
  std::string name;
  int n;
  PreemptionOptions preemption;
  int64_t tests;
  int untested;
  int steps;
  int left;
};

class ThesisTables : public ::testing::TestWithParam<ThesisTable> {};

TEST_P(ThesisTables, LiveRunMakesExactlyTheTestsOfTheTable) {
  const ThesisTable& t = GetParam();
  const LineScene scene = MakeLineScene(t.n, 0.6, 2);
  const LineEstimator estimator = MakeEstimator<LineEstimator>(scene);
  auto report = PreemptiveRansac<LineEstimator>(Preemptive(t.preemption)).Estimate(estimator);
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_EQ(report->tests, t.tests);
  EXPECT_EQ(report->untested_observations, t.untested);
  EXPECT_EQ(report->steps, t.steps);
  EXPECT_EQ(report->hypotheses_left, t.left);
  EXPECT_EQ(report->final_tests, t.n);  // the winner's inliers; no refinement
  EXPECT_EQ(estimator.residual_calls, t.tests + t.n);
  const auto plan = ComputePreemptionSchedule(t.n, 500, t.preemption);
  ASSERT_TRUE(plan.ok());
  EXPECT_EQ(report->step_log, plan->steps);
  EXPECT_TRUE(report->success);
}

INSTANTIATE_TEST_SUITE_P(
    AppendixD, ThesisTables,
    ::testing::Values(ThesisTable{"D1_N500", 500, NisterPreemption(100), 96'800, 0, 5, 31},
                      ThesisTable{"D1_N1000", 1000, NisterPreemption(100), 99'400, 100, 9, 1},
                      ThesisTable{"D1_N2000", 2000, NisterPreemption(100), 99'400, 1'100, 9, 1},
                      ThesisTable{"D2", 2000, NisterPreemption(222), 220'668, 2, 9, 1},
                      ThesisTable{"D3", 2000, BrumaPreemption({64, 70, 72, 80, 96, 192, 320, 1106}), 74'874, 0, 8, 3}),
    [](const auto& test) { return test.param.name; });

TEST(PreemptiveRansac, SameSeedSameRunDifferentSeedSameLine) {
  const LineScene scene = MakeLineScene(1000, 0.5, 3);
  const PreemptiveRansacOptions options = Preemptive(BrumaCoverAllPreemption());
  const LineEstimator e1 = MakeEstimator<LineEstimator>(scene), e2 = MakeEstimator<LineEstimator>(scene);
  auto r1 = PreemptiveRansac<LineEstimator>(options).Estimate(e1);
  auto r2 = PreemptiveRansac<LineEstimator>(options).Estimate(e2);
  ASSERT_TRUE(r1.ok() && r2.ok());
  EXPECT_EQ(r1->model, r2->model);
  EXPECT_EQ(r1->inliers, r2->inliers);
  EXPECT_EQ(r1->cost, r2->cost);
  EXPECT_EQ(r1->random_draws, r2->random_draws);
  EXPECT_EQ(r1->step_log, r2->step_log);
  // The shuffle (N − 1 draws) and 500 samples of 2 (no rejection is likely at these ranges).
  EXPECT_EQ(r1->random_draws, 999 + 1000);

  PreemptiveRansacOptions other = options;
  other.robust.seed = 18;
  const LineEstimator e3 = MakeEstimator<LineEstimator>(scene);
  auto r3 = PreemptiveRansac<LineEstimator>(other).Estimate(e3);
  ASSERT_TRUE(r3.ok());
  EXPECT_TRUE(r3->success);
  ExpectTrueLine(r3->model);
  EXPECT_LE(SymmetricDifference(r3->inliers, scene.inliers), 2);
}

TEST(PreemptiveRansac, RefinesTheWinnerOnlyWhenAskedAndAble) {
  const LineScene scene = MakeLineScene(1000, 0.6, 4);
  const RefinableLineEstimator refinable = MakeEstimator<RefinableLineEstimator>(scene);
  PreemptiveRansacOptions options = Preemptive(NisterPreemption(100));
  options.robust.refine_iterations = 1;
  auto refined = PreemptiveRansac<RefinableLineEstimator>(options).Estimate(refinable);
  ASSERT_TRUE(refined.ok());
  EXPECT_TRUE(refined->refined);
  EXPECT_EQ(refined->final_tests, 2000);  // inliers of the winner, then of the refined model
  ExpectExactAccounting(*refined, refinable.residual_calls, 1000);

  // Iterated: each pass re-scores all N; it stops when the inliers no longer change.
  options.robust.refine_iterations = 3;
  const RefinableLineEstimator iterated_estimator = MakeEstimator<RefinableLineEstimator>(scene);
  auto iterated = PreemptiveRansac<RefinableLineEstimator>(options).Estimate(iterated_estimator);
  ASSERT_TRUE(iterated.ok());
  EXPECT_TRUE(iterated->refined);
  EXPECT_EQ(iterated->final_tests % 1000, 0);
  EXPECT_GE(iterated->final_tests, 2000);
  EXPECT_LE(iterated->final_tests, 4000);
  EXPECT_LE(iterated->cost, refined->cost);
  ExpectExactAccounting(*iterated, iterated_estimator.residual_calls, 1000);

  options.robust.refine = false;
  const RefinableLineEstimator again = MakeEstimator<RefinableLineEstimator>(scene);
  auto plain = PreemptiveRansac<RefinableLineEstimator>(options).Estimate(again);
  ASSERT_TRUE(plain.ok());
  EXPECT_FALSE(plain->refined);
  EXPECT_EQ(plain->final_tests, 1000);
  EXPECT_LE(refined->cost, plain->cost);
}

TEST(PreemptiveRansac, ValenNodesWithTwoGeneratorsScoreGlobally) {
  const LineScene scene = MakeLineScene(1500, 0.6, 5);
  const TwoGeneratorLineEstimator estimator = MakeEstimator<TwoGeneratorLineEstimator>(scene);
  // Pixels of a 640x480 image over the [-10, 10]² square.
  std::vector<Eigen::Vector2d> pixels;
  for (const auto& p : scene.points) pixels.emplace_back((p.x() + 10) * 32, (p.y() + 10) * 24);
  ValenOptions valen;
  valen.max_node_features = 100;
  auto assign = [](const LocalEstimationNode& node) {
    return node.depth >= 3 ? NodeGenerator{.id = 1, .sample_size = 3} : NodeGenerator{};
  };
  auto sampler = ValenSampler::Create(valen, pixels, 640, 480, 2, assign);
  ASSERT_TRUE(sampler.ok()) << sampler.status();
  auto report =
      PreemptiveRansac<TwoGeneratorLineEstimator>(Preemptive(NisterPreemption(100))).Estimate(estimator, &*sampler);
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_TRUE(report->success) << report->reason;
  ExpectTrueLine(report->model);
  EXPECT_GT(estimator.calls_by_generator[0], 0);
  EXPECT_GT(estimator.calls_by_generator[1], 0);
  EXPECT_EQ(estimator.calls_by_generator[0] + estimator.calls_by_generator[1], report->samples);
  EXPECT_EQ(sampler->report().samples, report->samples);
  ExpectExactAccounting(*report, estimator.residual_calls, 1500);
}

TEST(PreemptiveRansac, WeightedSamplingByMatchScore) {
  const LineScene scene = MakeLineScene(1000, 0.3, 6);
  std::vector<double> score(scene.points.size(), 0.2);
  for (int i : scene.inliers) score[i] = 1.0;
  auto sampler = WeightedSampler::Create(score, 2);
  ASSERT_TRUE(sampler.ok());
  const LineEstimator estimator = MakeEstimator<LineEstimator>(scene);
  auto report =
      PreemptiveRansac<LineEstimator>(Preemptive(BrumaCoverAllPreemption(), 100)).Estimate(estimator, &*sampler);
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_TRUE(report->success);
  ExpectTrueLine(report->model);
  EXPECT_EQ(sampler->report().samples, 100);
}

TEST(PreemptiveRansac, TimeBudgetStopsGenerationAndScoring) {
  const LineScene scene = MakeLineScene(1000, 0.6, 7);
  // A budget spent at once: one hypothesis is generated and scored in the first step only.
  PreemptiveRansacOptions tiny = Preemptive(NisterPreemption(100));
  tiny.time_budget_s = 1e-9;
  const LineEstimator fast = MakeEstimator<LineEstimator>(scene);
  auto cut = PreemptiveRansac<LineEstimator>(tiny).Estimate(fast);
  ASSERT_TRUE(cut.ok()) << cut.status();
  EXPECT_EQ(cut->stop, RobustStop::kTimeBudget);
  EXPECT_EQ(cut->hypotheses_generated, 1);
  ASSERT_EQ(cut->step_log.size(), 1u);
  EXPECT_EQ(cut->tests, 100);
  ExpectExactAccounting(*cut, fast.residual_calls, 1000);

  // 50 hypotheses on blocks of 100 at 20 µs a test: step 1 alone takes 0.1 s > 0.05 s.
  PreemptiveRansacOptions budget = Preemptive(NisterPreemption(100), 50);
  budget.time_budget_s = 0.05;
  const SlowLineEstimator slow = MakeEstimator<SlowLineEstimator>(scene);
  auto stopped = PreemptiveRansac<SlowLineEstimator>(budget).Estimate(slow);
  ASSERT_TRUE(stopped.ok());
  EXPECT_EQ(stopped->stop, RobustStop::kTimeBudget);
  ASSERT_EQ(stopped->step_log.size(), 1u);
  EXPECT_EQ(stopped->untested_observations, 900);
  ExpectExactAccounting(*stopped, slow.residual_calls, 1000);

  // A budget that is never reached changes nothing.
  PreemptiveRansacOptions ample = Preemptive(NisterPreemption(100));
  ample.time_budget_s = 60;
  const LineEstimator e1 = MakeEstimator<LineEstimator>(scene), e2 = MakeEstimator<LineEstimator>(scene);
  auto with = PreemptiveRansac<LineEstimator>(ample).Estimate(e1);
  auto without = PreemptiveRansac<LineEstimator>(Preemptive(NisterPreemption(100))).Estimate(e2);
  ASSERT_TRUE(with.ok() && without.ok());
  EXPECT_EQ(with->stop, RobustStop::kHypothesesExhausted);
  EXPECT_EQ(with->model, without->model);
  EXPECT_EQ(with->tests, 99'400);
}

TEST(PreemptiveRansac, DegenerateDataGivesAFailedReportNotACrash) {
  LineScene scene;
  scene.points.assign(300, Eigen::Vector2d(1, 2));
  const LineEstimator estimator = MakeEstimator<LineEstimator>(scene);
  PreemptiveRansacOptions options = Preemptive(NisterPreemption(100), 20);
  options.max_samples_per_hypothesis = 3;
  auto report = PreemptiveRansac<LineEstimator>(options).Estimate(estimator);
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_FALSE(report->success);
  EXPECT_EQ(report->stop, RobustStop::kNoHypothesis);
  EXPECT_EQ(report->samples, 60);
  EXPECT_EQ(report->degenerate_samples, 60);
  EXPECT_EQ(report->tests, 0);
  EXPECT_EQ(report->untested_observations, 300);
  EXPECT_FALSE(report->reason.empty());
}

TEST(PreemptiveRansac, NonFiniteObservationsAreOutliers) {
  LineScene scene = MakeLineScene(1000, 0.6, 8);
  for (int i = 0; i < 1000; i += 10) {
    scene.points[i] = Eigen::Vector2d(std::numeric_limits<double>::quiet_NaN(), 1.0);
    scene.inliers.erase(i);
  }
  const LineEstimator estimator = MakeEstimator<LineEstimator>(scene);
  for (CostFunction cost : {CostFunction::kInlierCount, CostFunction::kMsac, CostFunction::kCauchy}) {
    PreemptiveRansacOptions options = Preemptive(BrumaCoverAllPreemption());
    options.robust.evaluator.cost = cost;
    auto report = PreemptiveRansac<LineEstimator>(options).Estimate(estimator);
    ASSERT_TRUE(report.ok());
    EXPECT_TRUE(report->success) << CostFunctionName(cost);
    ExpectTrueLine(report->model);
    EXPECT_LE(SymmetricDifference(report->inliers, scene.inliers), 2) << CostFunctionName(cost);
    EXPECT_TRUE(std::isfinite(report->cost));
  }
}

TEST(PreemptiveRansac, TooFewInliersIsAFailedReportWithTheReason) {
  const LineScene scene = MakeLineScene(500, 0.0, 9);
  PreemptiveRansacOptions options = Preemptive(NisterPreemption(100));
  options.robust.min_inliers = 100;
  const LineEstimator estimator = MakeEstimator<LineEstimator>(scene);
  auto report = PreemptiveRansac<LineEstimator>(options).Estimate(estimator);
  ASSERT_TRUE(report.ok());
  EXPECT_FALSE(report->success);
  EXPECT_NE(report->reason.find("fewer than the 100 needed"), std::string::npos) << report->reason;
}

TEST(PreemptiveRansac, RefusesBadInputNamingTheField) {
  const LineScene scene = MakeLineScene(100, 0.6, 10);
  const LineEstimator estimator = MakeEstimator<LineEstimator>(scene);
  auto field = [&](const PreemptiveRansacOptions& options, Sampler* sampler = nullptr) {
    auto report = PreemptiveRansac<LineEstimator>(options).Estimate(estimator, sampler);
    EXPECT_FALSE(report.ok());
    if (!report.ok()) {
      EXPECT_EQ(report.status().code(), absl::StatusCode::kInvalidArgument);
    }
    return report.ok() ? std::string("(ok)") : ErrorField(report.status());
  };
  PreemptiveRansacOptions o = Preemptive(NisterPreemption(100));
  o.num_hypotheses = 0;
  EXPECT_EQ(field(o), "num_hypotheses");
  EXPECT_EQ(field(Preemptive(NisterPreemption(0))), "preemption.block_size");
  EXPECT_EQ(field(Preemptive(BrumaPreemption({100}, 1.5))), "preemption.rejection_factor");
  EXPECT_EQ(field(Preemptive(BrumaPreemption({100}, std::numeric_limits<double>::quiet_NaN()))),
            "preemption.rejection_factor");
  EXPECT_EQ(field(Preemptive(BrumaPreemption({}))), "preemption.blocks");
  o = Preemptive(NisterPreemption(100));
  o.robust.evaluator.inlier_threshold = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(field(o), "robust.evaluator.inlier_threshold");
  o = Preemptive(NisterPreemption(100));
  o.time_budget_s = -1;
  EXPECT_EQ(field(o), "time_budget_s");
  o = Preemptive(NisterPreemption(100));
  o.robust.min_inliers = -1;
  EXPECT_EQ(field(o), "robust.min_inliers");
  auto mismatched = UniformSampler::Create(10, 2);
  ASSERT_TRUE(mismatched.ok());
  EXPECT_EQ(field(Preemptive(NisterPreemption(100)), &*mismatched), "sampler");

  LineEstimator one;
  one.points = {Eigen::Vector2d(1, 1)};
  auto few = PreemptiveRansac<LineEstimator>(Preemptive(NisterPreemption(100))).Estimate(one);
  ASSERT_FALSE(few.ok());
  EXPECT_EQ(ErrorField(few.status()), "observations");
  auto none = Ransac<LineEstimator>(RansacOptions{}).Estimate(LineEstimator{});
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(ErrorField(none.status()), "observations");
}

RansacOptions Depth(int max_iterations = 10000) {
  RansacOptions options;
  options.robust = Robust();
  options.max_iterations = max_iterations;
  return options;
}

TEST(Ransac, FindsTheLineAndStopsAdaptively) {
  const LineScene scene = MakeLineScene(2000, 0.6, 11);
  const RefinableLineEstimator estimator = MakeEstimator<RefinableLineEstimator>(scene);
  auto report = Ransac<RefinableLineEstimator>(Depth()).Estimate(estimator);
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_TRUE(report->success) << report->reason;
  ExpectTrueLine(report->model);
  EXPECT_LE(SymmetricDifference(report->inliers, scene.inliers), 2);
  EXPECT_EQ(report->stop, RobustStop::kConverged);
  // 60% inliers, samples of 2, confidence 0.999: about 16 samples suffice.
  EXPECT_LT(report->steps, 100);
  EXPECT_EQ(report->samples, report->steps);
  // Depth-first: every hypothesis on every observation.
  EXPECT_EQ(report->tests, static_cast<int64_t>(report->hypotheses_generated) * 2000);
  EXPECT_EQ(report->untested_observations, 0);
  EXPECT_TRUE(report->step_log.empty());
  ExpectExactAccounting(*report, estimator.residual_calls, 2000);
}

TEST(Ransac, SameSeedSameRun) {
  const LineScene scene = MakeLineScene(800, 0.4, 12);
  const LineEstimator e1 = MakeEstimator<LineEstimator>(scene), e2 = MakeEstimator<LineEstimator>(scene);
  auto r1 = Ransac<LineEstimator>(Depth()).Estimate(e1);
  auto r2 = Ransac<LineEstimator>(Depth()).Estimate(e2);
  ASSERT_TRUE(r1.ok() && r2.ok());
  EXPECT_EQ(r1->model, r2->model);
  EXPECT_EQ(r1->inliers, r2->inliers);
  EXPECT_EQ(r1->steps, r2->steps);
  EXPECT_EQ(r1->random_draws, r2->random_draws);
}

TEST(Ransac, RunsToMaxIterationsWithoutStructureAndDegenerateDataFails) {
  const LineScene noise = MakeLineScene(300, 0.0, 13);
  const LineEstimator estimator = MakeEstimator<LineEstimator>(noise);
  auto report = Ransac<LineEstimator>(Depth(200)).Estimate(estimator);
  ASSERT_TRUE(report.ok());
  EXPECT_EQ(report->stop, RobustStop::kMaxIterations);
  EXPECT_EQ(report->steps, 200);

  LineScene same;
  same.points.assign(50, Eigen::Vector2d(3, 3));
  const LineEstimator degenerate = MakeEstimator<LineEstimator>(same);
  auto failed = Ransac<LineEstimator>(Depth(30)).Estimate(degenerate);
  ASSERT_TRUE(failed.ok());
  EXPECT_FALSE(failed->success);
  EXPECT_EQ(failed->stop, RobustStop::kNoHypothesis);
  EXPECT_EQ(failed->samples, 30);
  EXPECT_EQ(failed->tests, 0);
}

TEST(Ransac, RefusesBadOptionsNamingTheField) {
  const LineScene scene = MakeLineScene(100, 0.6, 14);
  const LineEstimator estimator = MakeEstimator<LineEstimator>(scene);
  RansacOptions o = Depth();
  o.confidence = 1.0;
  EXPECT_EQ(ErrorField(Ransac<LineEstimator>(o).Estimate(estimator).status()), "confidence");
  o = Depth(0);
  EXPECT_EQ(ErrorField(Ransac<LineEstimator>(o).Estimate(estimator).status()), "max_iterations");
  o = Depth(10);
  o.min_iterations = 11;
  EXPECT_EQ(ErrorField(Ransac<LineEstimator>(o).Estimate(estimator).status()), "min_iterations");
  o = Depth();
  o.robust.evaluator.inlier_threshold = 0;
  EXPECT_EQ(ErrorField(Ransac<LineEstimator>(o).Estimate(estimator).status()), "robust.evaluator.inlier_threshold");
}

TEST(Ransac, RequiredIterationsFollowTheConfidenceBound) {
  // log(0.01) / log(1 − 0.5²) = 16.008 -> 17.
  EXPECT_EQ(RansacRequiredIterations(50, 100, 2, 0.99, 1000), 17);
  EXPECT_EQ(RansacRequiredIterations(100, 100, 5, 0.99, 1000), 0);
  EXPECT_EQ(RansacRequiredIterations(0, 100, 5, 0.99, 1000), 1000);
  EXPECT_EQ(RansacRequiredIterations(1, 1000000, 8, 0.999, 1000), 1000);
}

TEST(HypothesisEvaluator, CostsOfEachFunction) {
  HypothesisEvaluatorOptions o;
  o.inlier_threshold = 2.0;
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();

  o.cost = CostFunction::kInlierCount;
  const HypothesisEvaluator count(o);
  EXPECT_EQ(count.Cost(3.9), 0.0);
  EXPECT_EQ(count.Cost(4.0), 0.0);
  EXPECT_EQ(count.Cost(4.1), 1.0);
  EXPECT_EQ(count.Cost(nan), 1.0);

  o.cost = CostFunction::kMsac;
  const HypothesisEvaluator msac(o);
  EXPECT_EQ(msac.Cost(1.5), 1.5);
  EXPECT_EQ(msac.Cost(9.0), 4.0);
  EXPECT_EQ(msac.Cost(inf), 4.0);
  EXPECT_EQ(msac.Cost(nan), 4.0);
  EXPECT_EQ(msac.OutlierCost(), 4.0);

  o.cost = CostFunction::kCauchy;
  const HypothesisEvaluator cauchy(o);
  EXPECT_DOUBLE_EQ(cauchy.Cost(4.0), std::log(2.0));
  EXPECT_DOUBLE_EQ(cauchy.Cost(12.0), std::log(4.0));
  EXPECT_DOUBLE_EQ(cauchy.Cost(inf), std::log1p(1e6));
  EXPECT_DOUBLE_EQ(cauchy.Cost(nan), std::log1p(1e6));
  EXPECT_DOUBLE_EQ(cauchy.Cost(4e7), std::log1p(1e6));

  EXPECT_TRUE(count.IsInlier(4.0));
  EXPECT_FALSE(count.IsInlier(nan));
  EXPECT_FALSE(count.IsInlier(inf));
}

TEST(HypothesisEvaluator, RefusesBadThresholds) {
  for (double t :
       {0.0, -1.0, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(), 1e200}) {
    HypothesisEvaluatorOptions o;
    o.inlier_threshold = t;
    EXPECT_EQ(ErrorField(o.Check()), "inlier_threshold") << t;
  }
  HypothesisEvaluatorOptions o;
  o.cost = static_cast<CostFunction>(7);
  EXPECT_EQ(ErrorField(o.Check()), "cost");
}

}  // namespace
}  // namespace marrt
