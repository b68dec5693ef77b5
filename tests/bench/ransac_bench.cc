// marrt-bench ransac: the robust two-view estimation of the Scene Understander (thesis 4.4.5,
// appendices C and D) against OpenCV, all in one process on the same seeded problems — the
// comparison the thesis left as future work: BRUMA against Nistér's preemption function, VALEN
// against global uniform sampling, and both against depth-first RANSAC and OpenCV's
// findEssentialMat (RANSAC and USAC_MAGSAC) + recoverPose.
//
// Problems: a calibrated 640 × 480 camera with f = 500 px; a random relative motion (rotation up
// to 0.3 rad about a random axis, unit baseline in a random direction); N points in front of
// both cameras and inside both images, at depths 2–10 (non-planar) or all on one plane through
// depth 6 tilted up to 0.5 rad (planar); Gaussian pixel noise; a fraction of the correspondences
// replaced by outliers (the current position drawn uniformly in the image). Deterministic: the
// raw output of std::mt19937_64 is mapped to doubles by hand (synthetic_geometry.h).
//
// Per cell (scene, N, outlier ratio, noise) and method: success rate (rotation error < 0.5° and
// translation-direction error < 2°), the share of trials that gave no pose at all, median
// rotation and translation-direction errors (a trial without a pose counts as 180°), median
// inliers found, median hypothesis × observation tests (ours), and median wall time of the
// robust estimate and of estimate + pose, with the ratio of the latter to OpenCV RANSAC's in the
// same cell. Our pose is PoseEstimator::FromEssential on the winner, which refuses coplanar
// inliers by design (E is ambiguous on a plane), so our E-only methods give no pose on planar
// scenes; OpenCV's recoverPose always answers. Everything runs on one thread
// (cv::setNumThreads(1)); the machines are shared and noisy, so read ratios more than absolutes.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "server/core/understand/estimators/essential_estimator.h"
#include "server/core/understand/pose/pose_estimator.h"
#include "server/core/understand/robust_estimation.h"
#include "server/core/understand/robust_winner.h"
#include "tests/bench/bench_command.h"
#include "tests/core/understand/synthetic_geometry.h"

namespace marrt::bench {
namespace {

using testing::GeometryRng;

constexpr int kDefaultTrials = 20;

constexpr char kUsage[] =
    "usage: marrt-bench ransac [--trials K] [--sizes 100,500,2000] [--outliers 0,25,50,70]\n"
    "                          [--noise 0.5,1] [--scenes nonplanar,planar] [--methods m1,m2,...]\n"
    "                          [--seed S] [--json FILE]\n"
    "\n"
    "Robust two-view estimation (essential matrix + pose) on seeded synthetic correspondences with\n"
    "exact ground truth, ours against OpenCV, every method on the same problems in one process.\n"
    "Per cell and method: success rate (rotation error < 0.5 deg and translation-direction error\n"
    "< 2 deg), medians of the errors, inliers, tests and wall time, and the time ratio against\n"
    "OpenCV RANSAC. Prints a markdown table and a goal line (N = 500, 50% outliers, non-planar:\n"
    "<= 5 ms median and >= 99% success).\n"
    "\n"
    "  --trials K      problems per cell (default 20: the full default grid, 48 cells x 8 methods,\n"
    "                  takes about 2 minutes on one core of the 2-core dev machine, Release build;\n"
    "                  use >= 200 for the issue's full run, restricted with the flags below)\n"
    "  --sizes L       correspondences N (default 100,500,2000)\n"
    "  --outliers L    outlier ratios in percent (default 0,25,50,70)\n"
    "  --noise L       pixel noise sigma (default 0.5,1); the inlier threshold is 2 sigma px\n"
    "  --scenes L      nonplanar, planar (default both)\n"
    "  --methods L     of ransac, nister, bruma-d2, bruma-d3, bruma-cover, valen-bruma, bruma-cover-m2000,\n"
    "                  valen128-m2000, valen256-m2000,\n"
    "                  opencv-ransac, opencv-magsac (default all)\n"
    "  --seed S        seed of the problems and of every method (default 1)\n"
    "  --json FILE     also write the results as JSON\n"
    "  --help          this text\n";

constexpr double kFocal = 500.0;
constexpr int kWidth = 640, kHeight = 480;
constexpr double kCx = 320.0, kCy = 240.0;
constexpr double kMaxRotationErrorDeg = 0.5, kMaxTranslationErrorDeg = 2.0;
constexpr double kGoalMs = 5.0, kGoalSuccess = 0.99;

int Fail(const std::string& message) {
  std::fprintf(stderr, "marrt-bench ransac: %s\n\n%s", message.c_str(), kUsage);
  return 2;
}

// ---------------------------------------------------------------------------------------------
// Problems.

struct Problem {
  Rigid3d cur_from_ref;                         // ground truth, unit baseline
  std::vector<Eigen::Vector2d> ref, cur;        // normalised coordinates
  std::vector<Eigen::Vector2d> ref_px, cur_px;  // pixels
  // The current positions clamped to the image (noise can push a border feature out by a
  // fraction of a pixel; a tracker's features are always inside): VALEN's partition input.
  std::vector<Eigen::Vector2d> cur_positions_px;
  int true_inliers = 0;
  std::vector<int> inlier_indices;  // the correspondences left as they were (ground truth)
};

Eigen::Vector2d ToPixel(const Eigen::Vector2d& xy) { return {kFocal * xy.x() + kCx, kFocal * xy.y() + kCy}; }
Eigen::Vector2d ToNormalised(const Eigen::Vector2d& px) { return {(px.x() - kCx) / kFocal, (px.y() - kCy) / kFocal}; }
bool InImage(const Eigen::Vector2d& px) { return px.x() >= 0 && px.x() < kWidth && px.y() >= 0 && px.y() < kHeight; }

Problem MakeProblem(int n, double outlier_ratio, double noise_px, bool planar, GeometryRng* rng) {
  Problem p;
  const Eigen::Matrix3d r = rng->Rotation(0.3);
  p.cur_from_ref = Rigid3d(r, rng->UnitVector());
  Eigen::Vector3d normal = Eigen::Vector3d(0, 0, -1);
  double distance = 0.0;
  if (planar) {
    normal = rng->Rotation(0.5) * Eigen::Vector3d(0, 0, -1);
    distance = 6.0 * -normal.z();  // nᵀX + d = 0 through (0, 0, 6)
  }
  std::vector<Eigen::Vector2d> ref_px, cur_px;
  for (int attempts = 0; static_cast<int>(ref_px.size()) < n && attempts < 1000 * (n + 10); ++attempts) {
    const Eigen::Vector2d px(rng->Uniform(0, kWidth), rng->Uniform(0, kHeight));
    const Eigen::Vector2d xy = ToNormalised(px);
    double depth = rng->Uniform(2.0, 10.0);
    if (planar) {
      const double denom = normal.dot(xy.homogeneous());
      if (!(denom < 0.0)) continue;
      depth = -distance / denom;
      if (depth < 1.0 || depth > 20.0) continue;
    }
    const Eigen::Vector3d x_cur = p.cur_from_ref * (depth * xy.homogeneous());
    if (x_cur.z() < 0.5) continue;
    const Eigen::Vector2d c_px = ToPixel(x_cur.hnormalized());
    if (!InImage(c_px)) continue;
    ref_px.push_back(px);
    cur_px.push_back(c_px);
  }
  n = static_cast<int>(ref_px.size());
  // Outliers: a random subset, the current position redrawn uniformly in the image.
  std::vector<int> order(n);
  for (int i = 0; i < n; ++i) order[i] = i;
  const int outliers = static_cast<int>(std::lround(outlier_ratio * n));
  for (int k = 0; k < outliers; ++k) {
    const int j = k + std::min(n - k - 1, static_cast<int>(rng->Uniform(0.0, 1.0) * (n - k)));
    std::swap(order[k], order[j]);
    cur_px[order[k]] = Eigen::Vector2d(rng->Uniform(0, kWidth), rng->Uniform(0, kHeight));
  }
  p.true_inliers = n - outliers;
  for (int k = outliers; k < n; ++k) p.inlier_indices.push_back(order[k]);
  std::sort(p.inlier_indices.begin(), p.inlier_indices.end());
  for (int i = 0; i < n; ++i) {
    ref_px[i] += Eigen::Vector2d(rng->Gaussian(noise_px), rng->Gaussian(noise_px));
    cur_px[i] += Eigen::Vector2d(rng->Gaussian(noise_px), rng->Gaussian(noise_px));
    p.ref.push_back(ToNormalised(ref_px[i]));
    p.cur.push_back(ToNormalised(cur_px[i]));
  }
  for (const Eigen::Vector2d& c : cur_px) {
    p.cur_positions_px.emplace_back(std::clamp(c.x(), 0.0, static_cast<double>(kWidth)),
                                    std::clamp(c.y(), 0.0, static_cast<double>(kHeight)));
  }
  p.ref_px = std::move(ref_px);
  p.cur_px = std::move(cur_px);
  return p;
}

// ---------------------------------------------------------------------------------------------
// Methods.

struct Outcome {
  bool has_pose = false;
  Rigid3d cur_from_ref;
  int inliers = 0;
  int64_t tests = -1;  // -1: not reported (OpenCV)
  double estimate_ms = 0.0, total_ms = 0.0;
};

using Clock = std::chrono::steady_clock;
double Ms(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double, std::milli>(b - a).count(); }

struct Method {
  std::string name;
  std::string description;
  std::function<Outcome(const Problem&, double threshold_px, uint64_t seed)> run;
};

Outcome RunOurs(const RobustEstimationOptions& base, const Problem& p, double threshold_px, uint64_t seed) {
  Outcome o;
  RobustEstimationOptions options = base;
  options.seed = seed;
  const double threshold = threshold_px / kFocal;
  const auto t0 = Clock::now();
  const EssentialEstimator estimator(p.ref, p.cur);
  const auto report = EstimateRobustly(estimator, options, threshold, p.cur_positions_px, kWidth, kHeight);
  const auto t1 = Clock::now();
  o.estimate_ms = Ms(t0, t1);
  if (!report.ok()) {
    std::fprintf(stderr, "marrt-bench ransac: %s\n", std::string(report.status().message()).c_str());
  } else {
    o.inliers = static_cast<int>(report->inliers.size());
    o.tests = report->tests;

    if (report->success) {
      PoseEstimatorOptions pose_options;
      pose_options.inlier_threshold = threshold;
      pose_options.noise_sigma = 0.5 * threshold;
      pose_options.max_reprojection = 2.0 * threshold;
      const PoseEstimator pose_estimator(pose_options);
      const absl::StatusOr<TwoViewPose> pose = pose_estimator.FromEssential(report->model, p.ref, p.cur);
      if (pose.ok()) {
        o.has_pose = true;
        o.cur_from_ref = pose->cur_from_ref;
      }
    }
  }
  o.total_ms = Ms(t0, Clock::now());
  return o;
}

// The ceiling of our methods on a problem: the true essential matrix handed to the same last
// stage every scheme ends with (FinalizeWinner: inliers at the same threshold, iterated
// refinement) and to the same PosEst. A trial it fails is one where the inliers that the data
// itself shows at this threshold (some true inliers fall outside it, a few outliers land on
// their epipolar lines) move the best fit past the success bounds: no search can do better.
Outcome RunOracle(const Problem& p, double threshold_px, uint64_t /*seed*/) {
  Outcome o;
  const double threshold = threshold_px / kFocal;
  const auto t0 = Clock::now();
  const EssentialEstimator estimator(p.ref, p.cur);
  const Eigen::Vector3d& t = p.cur_from_ref.translation;
  Eigen::Matrix3d skew;
  skew << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
  RobustOptions robust;
  robust.evaluator.inlier_threshold = threshold;
  RobustReport<Eigen::Matrix3d> report;
  FinalizeWinner(estimator, robust, HypothesisEvaluator(robust.evaluator),
                 Eigen::Matrix3d(skew * p.cur_from_ref.rotation), &report);
  o.estimate_ms = Ms(t0, Clock::now());
  o.inliers = static_cast<int>(report.inliers.size());
  PoseEstimatorOptions pose_options;
  pose_options.inlier_threshold = threshold;
  pose_options.noise_sigma = 0.5 * threshold;
  pose_options.max_reprojection = 2.0 * threshold;
  const absl::StatusOr<TwoViewPose> pose = PoseEstimator(pose_options).FromEssential(report.model, p.ref, p.cur);
  if (pose.ok()) {
    o.has_pose = true;
    o.cur_from_ref = pose->cur_from_ref;
  }
  o.total_ms = Ms(t0, Clock::now());
  return o;
}

Outcome RunOpenCv(int method, const Problem& p, double threshold_px, uint64_t seed) {
  Outcome o;
  std::vector<cv::Point2d> ref(p.ref_px.size()), cur(p.cur_px.size());
  for (size_t i = 0; i < ref.size(); ++i) {
    ref[i] = cv::Point2d(p.ref_px[i].x(), p.ref_px[i].y());
    cur[i] = cv::Point2d(p.cur_px[i].x(), p.cur_px[i].y());
  }
  const cv::Mat k = (cv::Mat_<double>(3, 3) << kFocal, 0, kCx, 0, kFocal, kCy, 0, 0, 1);
  cv::theRNG().state = seed;
  const auto t0 = Clock::now();
  cv::Mat mask, e;
  try {
    e = cv::findEssentialMat(ref, cur, k, method, 0.999, threshold_px, mask);
  } catch (const cv::Exception&) {
    e = cv::Mat();
  }
  const auto t1 = Clock::now();
  o.estimate_ms = Ms(t0, t1);
  if (!e.empty() && e.rows >= 3 && e.cols == 3) {
    o.inliers = mask.empty() ? 0 : cv::countNonZero(mask);
    cv::Mat r, t;
    const cv::Mat e3 = e.rowRange(0, 3).clone();
    const int good = cv::recoverPose(e3, ref, cur, k, r, t, mask);
    if (good > 0) {
      Eigen::Matrix3d r_e;
      Eigen::Vector3d t_e;
      cv::cv2eigen(r, r_e);
      cv::cv2eigen(t, t_e);
      o.has_pose = true;
      o.cur_from_ref = Rigid3d(r_e, t_e.normalized());
    }
  }
  o.total_ms = Ms(t0, Clock::now());
  return o;
}

std::vector<Method> AllMethods() {
  auto ours = [](RobustEstimationOptions options) {
    return [options](const Problem& p, double threshold_px, uint64_t seed) {
      return RunOurs(options, p, threshold_px, seed);
    };
  };
  RobustEstimationOptions ransac;
  ransac.scheme = RobustScheme::kRansac;
  ransac.max_iterations = 1000;
  ransac.confidence = 0.999;
  RobustEstimationOptions nister;
  nister.scheme = RobustScheme::kPreemptiveNister;
  nister.hypotheses = 500;
  nister.block_size = 100;
  RobustEstimationOptions d2;
  d2.scheme = RobustScheme::kBruma;
  d2.hypotheses = 500;
  d2.blocks = {222};
  RobustEstimationOptions d3 = d2;
  d3.blocks = {64, 70, 72, 80, 96, 192, 320, 1106};
  RobustEstimationOptions cover = d2;
  cover.blocks.clear();
  RobustEstimationOptions valen = cover;
  valen.sampler = SamplerChoice::kValen;
  // The two-view initialiser's default (two_view_initializer.h): more hypotheses, since the
  // 5-point solver gives ~4.7 of them a sample.
  RobustEstimationOptions cover_m2000 = cover;
  cover_m2000.hypotheses = 2000;
  // VALEN with larger nodes (n_max 128 and 256 of N = 500: 4 and 2 nodes' worth of features), at
  // the initialiser's M: how far locality costs accuracy as the nodes grow towards the image.
  RobustEstimationOptions valen_128 = cover_m2000;
  valen_128.sampler = SamplerChoice::kValen;
  valen_128.valen.max_node_features = 128;
  RobustEstimationOptions valen_256 = valen_128;
  valen_256.valen.max_node_features = 256;
  return {
      {"ransac", "ours, depth-first RANSAC (MSAC, <= 1000 samples, confidence 0.999)", ours(ransac)},
      {"nister", "ours, Preemptive RANSAC, Nister's function (B = 100, M = 500)", ours(nister)},
      {"bruma-d2", "ours, BRUMA fixed B = 222 (table D.2), M = 500", ours(d2)},
      {"bruma-d3", "ours, BRUMA blocks 64,70,72,80,96,192,320,1106 (table D.3), M = 500", ours(d3)},
      {"bruma-cover", "ours, BRUMA cover-all, M = 500", ours(cover)},
      {"valen-bruma", "ours, VALEN sampler + BRUMA cover-all, M = 500", ours(valen)},
      {"bruma-cover-m2000", "ours, BRUMA cover-all, M = 2000 (the initialiser's default)", ours(cover_m2000)},
      {"valen128-m2000", "ours, VALEN (n_max 128) + BRUMA cover-all, M = 2000", ours(valen_128)},
      {"valen256-m2000", "ours, VALEN (n_max 256) + BRUMA cover-all, M = 2000", ours(valen_256)},
      {"opencv-ransac", "cv::findEssentialMat(RANSAC, 0.999) + cv::recoverPose",
       [](const Problem& p, double t, uint64_t s) { return RunOpenCv(cv::RANSAC, p, t, s); }},
      {"opencv-magsac", "cv::findEssentialMat(USAC_MAGSAC, 0.999) + cv::recoverPose",
       [](const Problem& p, double t, uint64_t s) { return RunOpenCv(cv::USAC_MAGSAC, p, t, s); }},
      {"oracle", "reference, not a method: the true E through the same inlier selection, refinement and PosEst",
       RunOracle},
  };
}

// ---------------------------------------------------------------------------------------------
// Accounting.

double Median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const size_t k = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + k, v.end());
  if (v.size() % 2 == 1) return v[k];
  const double hi = v[k];
  std::nth_element(v.begin(), v.begin() + k - 1, v.end());
  return 0.5 * (v[k - 1] + hi);
}

struct Cell {
  bool planar = false;
  int n = 0;
  int outlier_pct = 0;
  double noise_px = 0.0;
};

std::string SceneName(bool planar) { return planar ? "planar" : "nonplanar"; }

struct Result {
  Cell cell;
  std::string method;
  int trials = 0;
  double success = 0.0, no_pose = 0.0;
  double rot_deg = 0.0, trans_deg = 0.0, inliers = 0.0, true_inliers = 0.0, tests = -1.0;
  double estimate_ms = 0.0, total_ms = 0.0, ratio = 0.0;  // ratio: total_ms / OpenCV RANSAC's
};

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double c = std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0);
  return std::acos(c) * 180.0 / M_PI;
}

uint64_t Mix(uint64_t x) {  // splitmix64
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

std::vector<Result> RunCell(const Cell& cell, const std::vector<Method>& methods, int trials, uint64_t seed) {
  const size_t m = methods.size();
  std::vector<std::vector<double>> rot(m), trans(m), inl(m), tests(m), est(m), tot(m);
  std::vector<int> successes(m, 0), no_pose(m, 0);
  std::vector<double> true_inliers;
  const double threshold_px = 2.0 * cell.noise_px;
  const uint64_t cell_seed = Mix(seed ^ Mix(static_cast<uint64_t>(cell.n) * 1000003ULL + cell.outlier_pct * 101ULL +
                                            static_cast<uint64_t>(cell.noise_px * 10) * 7ULL + (cell.planar ? 1 : 0)));
  for (int t = 0; t < trials; ++t) {
    const uint64_t trial_seed = Mix(cell_seed + static_cast<uint64_t>(t));
    GeometryRng rng(trial_seed);
    const Problem p = MakeProblem(cell.n, cell.outlier_pct / 100.0, cell.noise_px, cell.planar, &rng);
    true_inliers.push_back(p.true_inliers);
    for (size_t k = 0; k < m; ++k) {
      const Outcome o = methods[k].run(p, threshold_px, Mix(trial_seed + 17 * (k + 1)) | 1ULL);
      double re = 180.0, te = 180.0;
      if (o.has_pose) {
        re = RotationAngleDeg(o.cur_from_ref.rotation, p.cur_from_ref.rotation);
        te = AngleDeg(o.cur_from_ref.translation, p.cur_from_ref.translation);
      } else {
        ++no_pose[k];
      }
      if (re < kMaxRotationErrorDeg && te < kMaxTranslationErrorDeg) ++successes[k];
      rot[k].push_back(re);
      trans[k].push_back(te);
      inl[k].push_back(o.inliers);
      if (o.tests >= 0) tests[k].push_back(static_cast<double>(o.tests));
      est[k].push_back(o.estimate_ms);
      tot[k].push_back(o.total_ms);
    }
  }
  std::vector<Result> results;
  double opencv_ms = std::numeric_limits<double>::quiet_NaN();
  for (size_t k = 0; k < m; ++k) {
    if (methods[k].name == "opencv-ransac") opencv_ms = Median(tot[k]);
  }
  for (size_t k = 0; k < m; ++k) {
    Result r;
    r.cell = cell;
    r.method = methods[k].name;
    r.trials = trials;
    r.success = static_cast<double>(successes[k]) / trials;
    r.no_pose = static_cast<double>(no_pose[k]) / trials;
    r.rot_deg = Median(rot[k]);
    r.trans_deg = Median(trans[k]);
    r.inliers = Median(inl[k]);
    r.true_inliers = Median(true_inliers);
    r.tests = tests[k].empty() ? -1.0 : Median(tests[k]);
    r.estimate_ms = Median(est[k]);
    r.total_ms = Median(tot[k]);
    r.ratio = r.total_ms / opencv_ms;
    results.push_back(r);
  }
  return results;
}

std::string Num(double v, int precision) {
  if (std::isnan(v)) return "-";
  return absl::StrFormat("%.*f", precision, v);
}

std::string MarkdownTable(const std::vector<Result>& results) {
  std::string s =
      "| scene | N | outl. | noise px | method | success | no pose | med rot deg | med trans deg | "
      "med inliers (true) | med tests | med ms E | med ms E+pose | x OpenCV RANSAC |\n"
      "|---|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  for (const Result& r : results) {
    absl::StrAppend(
        &s, absl::StrFormat(
                "| %s | %d | %d%% | %.1f | %s | %.1f%% | %.1f%% | %s | %s | %.0f (%.0f) | %s | %s | %s | %s |\n",
                SceneName(r.cell.planar), r.cell.n, r.cell.outlier_pct, r.cell.noise_px, r.method, 100.0 * r.success,
                100.0 * r.no_pose, Num(r.rot_deg, 3), Num(r.trans_deg, 3), r.inliers, r.true_inliers,
                r.tests < 0 ? std::string("-") : absl::StrFormat("%.0f", r.tests), Num(r.estimate_ms, 2),
                Num(r.total_ms, 2), Num(r.ratio, 2)));
  }
  return s;
}

std::string GoalLines(const std::vector<Result>& results) {
  std::string s;
  for (double noise : {0.5, 1.0}) {
    std::vector<std::string> meet, miss;
    std::string ceiling;
    for (const Result& r : results) {
      if (r.cell.planar || r.cell.n != 500 || r.cell.outlier_pct != 50 || r.cell.noise_px != noise) continue;
      if (r.method == "oracle") {
        absl::StrAppend(&ceiling, absl::StrFormat("  ceiling (oracle): %.1f%% of the trials can succeed at all\n",
                                                  100.0 * r.success));
        continue;
      }
      const bool fast = r.total_ms <= kGoalMs, good = r.success >= kGoalSuccess;
      const std::string what = absl::StrFormat("%s (%.2f ms, %.1f%%)", r.method, r.total_ms, 100.0 * r.success);
      if (fast && good) {
        meet.push_back(what);
      } else {
        miss.push_back(absl::StrCat(what, !fast && !good ? " too slow and too few successes"
                                          : !fast        ? " too slow"
                                                         : " too few successes"));
      }
    }
    if (meet.empty() && miss.empty()) continue;
    absl::StrAppend(&s,
                    absl::StrFormat("Goal (N = 500, 50%% outliers, noise %.1f px, non-planar: median E+pose <= %.0f ms "
                                    "and success >= %.0f%%, %d trials):\n",
                                    noise, kGoalMs, 100.0 * kGoalSuccess, results.front().trials));
    absl::StrAppend(&s, "  meet: ", meet.empty() ? std::string("none") : absl::StrJoin(meet, "; "), "\n");
    absl::StrAppend(&s, "  fall short: ", miss.empty() ? std::string("none") : absl::StrJoin(miss, "; "), "\n");
    absl::StrAppend(&s, ceiling);
  }
  return s;
}

std::string JsonNum(double v) { return std::isfinite(v) ? absl::StrFormat("%.6g", v) : std::string("null"); }

std::string Json(const std::vector<Result>& results, int trials, uint64_t seed) {
  std::string s = absl::StrFormat(
      "{\n  \"trials\": %d,\n  \"seed\": %d,\n  \"focal_px\": %.0f,\n  \"width\": %d,\n"
      "  \"height\": %d,\n  \"results\": [\n",
      trials, seed, kFocal, kWidth, kHeight);
  for (size_t i = 0; i < results.size(); ++i) {
    const Result& r = results[i];
    absl::StrAppend(
        &s, absl::StrFormat(
                "    {\"scene\": \"%s\", \"n\": %d, \"outlier_pct\": %d, \"noise_px\": %.2f, \"method\": \"%s\", "
                "\"trials\": %d, \"success\": %s, \"no_pose\": %s, \"median_rotation_deg\": %s, "
                "\"median_translation_deg\": %s, \"median_inliers\": %s, \"true_inliers\": %s, "
                "\"median_tests\": %s, \"median_estimate_ms\": %s, \"median_total_ms\": %s, "
                "\"ratio_to_opencv_ransac\": %s}%s\n",
                SceneName(r.cell.planar), r.cell.n, r.cell.outlier_pct, r.cell.noise_px, r.method, r.trials,
                JsonNum(r.success), JsonNum(r.no_pose), JsonNum(r.rot_deg), JsonNum(r.trans_deg), JsonNum(r.inliers),
                JsonNum(r.true_inliers), r.tests < 0 ? "null" : JsonNum(r.tests), JsonNum(r.estimate_ms),
                JsonNum(r.total_ms), JsonNum(r.ratio), i + 1 < results.size() ? "," : ""));
  }
  absl::StrAppend(&s, "  ]\n}\n");
  return s;
}

template <typename T, typename Parse>
bool ParseList(const std::string& value, std::vector<T>* out, const Parse& parse) {
  out->clear();
  for (absl::string_view part : absl::StrSplit(value, ',', absl::SkipEmpty())) {
    T v;
    if (!parse(std::string(part), &v)) return false;
    out->push_back(v);
  }
  return !out->empty();
}

int RunRansacBench(int argc, char** argv) {
  int trials = kDefaultTrials;
  uint64_t seed = 1;
  std::vector<int> sizes = {100, 500, 2000}, outliers = {0, 25, 50, 70};
  std::vector<double> noises = {0.5, 1.0};
  std::vector<bool> scenes = {false, true};
  std::string json_path;
  const std::vector<Method> all = AllMethods();
  std::vector<Method> methods = all;
  for (int i = 1; i < argc; ++i) {
    std::string flag = argv[i], value;
    const size_t eq = flag.find('=');
    const bool inline_value = eq != std::string::npos;
    if (inline_value) {
      value = flag.substr(eq + 1);
      flag = flag.substr(0, eq);
    }
    auto next_value = [&]() -> bool {
      if (inline_value) return true;
      if (i + 1 >= argc) return false;
      value = argv[++i];
      return true;
    };
    if (flag == "--help" || flag == "-h") {
      std::fputs(kUsage, stdout);
      std::puts("\nMethods:");
      for (const Method& m : all) std::printf("  %-14s %s\n", m.name.c_str(), m.description.c_str());
      return 0;
    }
    if (!next_value()) return Fail(absl::StrCat(flag, ": expected a value"));
    if (flag == "--trials") {
      if (!absl::SimpleAtoi(value, &trials) || trials < 1)
        return Fail(absl::StrCat("--trials: expected an integer >= 1, got '", value, "'"));
    } else if (flag == "--seed") {
      if (!absl::SimpleAtoi(value, &seed))
        return Fail(absl::StrCat("--seed: expected an unsigned integer, got '", value, "'"));
    } else if (flag == "--json") {
      json_path = value;
    } else if (flag == "--sizes") {
      if (!ParseList<int>(value, &sizes,
                          [](const std::string& s, int* v) { return absl::SimpleAtoi(s, v) && *v >= 8; })) {
        return Fail(absl::StrCat("--sizes: expected integers >= 8 separated by commas, got '", value, "'"));
      }
    } else if (flag == "--outliers") {
      if (!ParseList<int>(value, &outliers,
                          [](const std::string& s, int* v) { return absl::SimpleAtoi(s, v) && *v >= 0 && *v <= 90; })) {
        return Fail(absl::StrCat("--outliers: expected percentages in [0, 90] separated by commas, got '", value, "'"));
      }
    } else if (flag == "--noise") {
      if (!ParseList<double>(value, &noises,
                             [](const std::string& s, double* v) { return absl::SimpleAtod(s, v) && *v > 0.0; })) {
        return Fail(absl::StrCat("--noise: expected positive pixel sigmas separated by commas, got '", value, "'"));
      }
    } else if (flag == "--scenes") {
      std::vector<bool> parsed;
      for (absl::string_view part : absl::StrSplit(value, ',', absl::SkipEmpty())) {
        if (part == "nonplanar") {
          parsed.push_back(false);
        } else if (part == "planar") {
          parsed.push_back(true);
        } else {
          return Fail(absl::StrCat("--scenes: expected nonplanar and/or planar, got '", part, "'"));
        }
      }
      if (parsed.empty()) return Fail("--scenes: empty list");
      scenes = parsed;
    } else if (flag == "--methods") {
      methods.clear();
      for (absl::string_view part : absl::StrSplit(value, ',', absl::SkipEmpty())) {
        const auto it = std::find_if(all.begin(), all.end(), [&](const Method& m) { return m.name == part; });
        if (it == all.end()) return Fail(absl::StrCat("--methods: unknown method '", part, "' (see --help)"));
        methods.push_back(*it);
      }
      if (methods.empty()) return Fail("--methods: empty list");
    } else {
      return Fail(absl::StrCat("unknown flag '", argv[i], "'"));
    }
  }
  cv::setNumThreads(1);
  std::vector<Result> results;
  for (bool planar : scenes) {
    for (int n : sizes) {
      for (int outlier_pct : outliers) {
        for (double noise : noises) {
          const Cell cell{planar, n, outlier_pct, noise};
          std::vector<Result> r = RunCell(cell, methods, trials, seed);
          std::fprintf(stderr, "done: %s N=%d outliers=%d%% noise=%.1f\n", SceneName(planar).c_str(), n, outlier_pct,
                       noise);
          results.insert(results.end(), r.begin(), r.end());
        }
      }
    }
  }
  std::printf(
      "marrt-bench ransac: %d trials per cell, seed %llu, f = %.0f px, %dx%d, inlier threshold 2 sigma px, "
      "success: rotation < %.1f deg and translation direction < %.1f deg; medians count a trial without a "
      "pose as 180 deg; one thread\n\n",
      trials, static_cast<unsigned long long>(seed), kFocal, kWidth, kHeight, kMaxRotationErrorDeg,
      kMaxTranslationErrorDeg);
  std::fputs(MarkdownTable(results).c_str(), stdout);
  std::printf("\n%s", GoalLines(results).c_str());
  if (!json_path.empty()) {
    std::FILE* f = std::fopen(json_path.c_str(), "w");
    if (f == nullptr) return Fail(absl::StrCat("--json: cannot write '", json_path, "'"));
    std::fputs(Json(results, trials, seed).c_str(), f);
    std::fclose(f);
  }
  return 0;
}

}  // namespace

MARRT_BENCH_COMMAND(ransac, "robust two-view estimation: ours (RANSAC, Nister, BRUMA, VALEN) vs OpenCV",
                    RunRansacBench);

}  // namespace marrt::bench
