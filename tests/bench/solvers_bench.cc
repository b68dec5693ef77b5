// marrt-bench solvers: microseconds per minimal solve of the Solver module (thesis 4.4.4; 5.4.4)
// against the libraries marrt would otherwise call, all in one run on the same seeded problems:
// the 5-point essential matrix (ours vs OpenGV fivept_stewenius / fivept_nister vs OpenCV
// findEssentialMat on exactly five points), the normalised 8-point (vs OpenGV eightpt, OpenCV
// findFundamentalMat FM_8POINT), the 4-point homography (vs OpenCV getPerspectiveTransform and
// findHomography) and P3P (vs OpenGV p3p_kneip / p3p_gao, OpenCV solveP3P). Per method: median
// and p90 µs per solve, the speed ratio against ours, the fraction of problems whose true model
// is among the solutions (accuracy sanity), the median error of the best solution and the mean
// number of solutions. The machines are shared and noisy: read the ratios, not the absolutes.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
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
#include <opencv2/imgproc.hpp>
#include <opengv/absolute_pose/CentralAbsoluteAdapter.hpp>
#include <opengv/absolute_pose/methods.hpp>
#include <opengv/relative_pose/CentralRelativeAdapter.hpp>
#include <opengv/relative_pose/methods.hpp>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "server/core/understand/solvers/essential_5pt.h"
#include "server/core/understand/solvers/essential_matrix.h"
#include "server/core/understand/solvers/fundamental_8pt.h"
#include "server/core/understand/solvers/homography_4pt.h"
#include "server/core/understand/solvers/p3p.h"
#include "tests/bench/bench_command.h"
#include "tests/core/understand/synthetic_geometry.h"

namespace marrt::bench {
namespace {

using testing::EssentialDistance;
using testing::GeometryRng;

constexpr char kUsage[] =
    "usage: marrt-bench solvers [--problems N] [--seed S] [--noise-px P] [--tolerance T] [--json FILE]\n"
    "\n"
    "Times every minimal solver of the Scene Understander against OpenGV and OpenCV on the same\n"
    "seeded random problems and checks that the true model is among the solutions.\n"
    "\n"
    "  --problems N    random problems per solver (default 2000)\n"
    "  --seed S        seed of the problems (default 1)\n"
    "  --noise-px P    Gaussian image noise, pixels at a 500 px focal length (default 0: exact data)\n"
    "  --tolerance T   a solution within T of the truth counts as found (default 1e-6; with noise,\n"
    "                  raise it, e.g. 0.05)\n"
    "  --json FILE     also write the results as JSON\n"
    "  --help          this text\n";

constexpr double kFocal = 500.0;

// ---------------------------------------------------------------------------------------------
// Problems.

struct RelativeProblem {
  std::vector<Eigen::Vector2d> ref, cur;  // normalised image coordinates
  Eigen::Matrix3d e_true;                 // curᵀ·E·ref = 0
  Eigen::Matrix3d h_true;                 // planar problems: cur ~ H·ref
};

std::vector<RelativeProblem> MakeRelativeProblems(int count, int points, bool planar, double noise_px, uint64_t seed) {
  GeometryRng rng(seed);
  std::vector<RelativeProblem> problems;
  for (int i = 0; i < count; ++i) {
    testing::TwoViewSceneOptions o;
    o.num_points = points;
    o.noise_px = noise_px;
    o.planar = planar;
    const testing::TwoViewScene s = testing::MakeTwoViewScene(o, &rng);
    RelativeProblem p{s.ref, s.cur, EssentialFromRelativePose(s.cur_from_ref), Eigen::Matrix3d::Zero()};
    if (planar) {
      p.h_true = s.cur_from_ref.RotationMatrix() -
                 s.cur_from_ref.translation * s.plane_normal_ref.transpose() / s.plane_distance;
    }
    problems.push_back(std::move(p));
  }
  return problems;
}

struct AbsoluteProblem {
  testing::AbsolutePoseScene scene;
};

std::vector<AbsoluteProblem> MakeAbsoluteProblems(int count, double noise_px, uint64_t seed) {
  GeometryRng rng(seed);
  std::vector<AbsoluteProblem> problems;
  for (int i = 0; i < count; ++i) problems.push_back({testing::MakeAbsolutePoseScene(3, noise_px, kFocal, &rng)});
  return problems;
}

double PoseError(const Rigid3d& a, const Rigid3d& b) {
  return (a.RotationMatrix() - b.RotationMatrix()).norm() + (a.translation - b.translation).norm();
}

// ---------------------------------------------------------------------------------------------
// Timing and accounting.

struct MethodResult {
  std::string problem;
  std::string method;
  std::vector<double> us;
  std::vector<double> best_errors;
  int64_t solutions = 0;
  int found = 0;
  double median_us = 0.0, p90_us = 0.0, ratio = 1.0;  // ratio: this method's median / ours
};

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * v.size()));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

// Runs `solve(i, errors)` on every problem: it returns the number of solutions and writes each
// solution's error against the truth. The first `warmup` problems run once untimed.
template <typename Solve>
MethodResult Run(const std::string& problem, const std::string& method, int count, double tolerance,
                 const Solve& solve) {
  MethodResult r;
  r.problem = problem;
  r.method = method;
  std::vector<double> errors;
  for (int i = 0; i < std::min(count, 50); ++i) solve(i, &errors);
  for (int i = 0; i < count; ++i) {
    errors.clear();
    const auto t0 = std::chrono::steady_clock::now();
    const int n = solve(i, &errors);
    const auto t1 = std::chrono::steady_clock::now();
    r.us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    r.solutions += n;
    double best = std::numeric_limits<double>::infinity();  // non-finite solutions never count
    for (double e : errors) {
      if (std::isfinite(e)) best = std::min(best, e);
    }
    r.best_errors.push_back(best);
    r.found += best < tolerance;
  }
  r.median_us = Percentile(r.us, 0.5);
  r.p90_us = Percentile(r.us, 0.9);
  return r;
}

// Errors of a stack of 3×3 matrices (OpenCV returns several as a 3n×3 Mat).
int StackedErrors(const cv::Mat& stacked, const Eigen::Matrix3d& truth, bool also_transposed,
                  std::vector<double>* errors) {
  if (stacked.empty() || stacked.cols != 3) return 0;
  const int n = stacked.rows / 3;
  for (int k = 0; k < n; ++k) {
    Eigen::Matrix3d m;
    cv::cv2eigen(stacked.rowRange(3 * k, 3 * k + 3), m);
    double e = EssentialDistance(m, truth);
    if (also_transposed) e = std::min(e, EssentialDistance(m, truth.transpose()));
    errors->push_back(e);
  }
  return n;
}

// OpenGV's relative-pose convention may be the transpose of ours: score against both.
double OpengvEssentialError(const Eigen::Matrix3d& e, const Eigen::Matrix3d& truth) {
  return std::min(EssentialDistance(e, truth), EssentialDistance(e, truth.transpose()));
}

// ---------------------------------------------------------------------------------------------
// The four benchmarks.

void BenchFivePoint(int count, double noise, double tolerance, uint64_t seed, std::vector<MethodResult>* out) {
  const std::vector<RelativeProblem> problems = MakeRelativeProblems(count, 5, false, noise, seed);
  std::vector<std::array<Eigen::Vector3d, 5>> x1(count), x2(count);
  std::vector<opengv::bearingVectors_t> b1(count), b2(count);
  std::vector<std::vector<cv::Point2d>> c1(count), c2(count);
  for (int i = 0; i < count; ++i) {
    for (int k = 0; k < 5; ++k) {
      x1[i][k] = problems[i].ref[k].homogeneous();
      x2[i][k] = problems[i].cur[k].homogeneous();
      b1[i].push_back(x1[i][k].normalized());
      b2[i].push_back(x2[i][k].normalized());
      c1[i].emplace_back(problems[i].ref[k].x(), problems[i].ref[k].y());
      c2[i].emplace_back(problems[i].cur[k].x(), problems[i].cur[k].y());
    }
  }
  const std::vector<int> indices = {0, 1, 2, 3, 4};
  const std::string name = "5-point E";
  out->push_back(Run(name, "marrt SolveEssential5pt (Nister)", count, tolerance, [&](int i, std::vector<double>* e) {
    Essential5ptSolutions s;
    const int n = SolveEssential5pt(x1[i], x2[i], &s);
    for (int k = 0; k < n; ++k) e->push_back(EssentialDistance(s[k], problems[i].e_true));
    return n;
  }));
  out->push_back(Run(name, "OpenGV fivept_stewenius", count, tolerance, [&](int i, std::vector<double>* e) {
    const opengv::relative_pose::CentralRelativeAdapter adapter(b1[i], b2[i]);
    const opengv::complexEssentials_t s = opengv::relative_pose::fivept_stewenius(adapter, indices);
    int real = 0;
    for (const auto& c : s) {
      if (c.imag().norm() > 1e-6 * c.real().norm()) continue;  // complex solutions
      ++real;
      e->push_back(OpengvEssentialError(c.real(), problems[i].e_true));
    }
    return real;
  }));
  out->push_back(Run(name, "OpenGV fivept_nister", count, tolerance, [&](int i, std::vector<double>* e) {
    const opengv::relative_pose::CentralRelativeAdapter adapter(b1[i], b2[i]);
    const opengv::essentials_t s = opengv::relative_pose::fivept_nister(adapter, indices);
    for (const auto& m : s) e->push_back(OpengvEssentialError(m, problems[i].e_true));
    return static_cast<int>(s.size());
  }));
  out->push_back(Run(name, "OpenCV findEssentialMat (5 pts)", count, tolerance, [&](int i, std::vector<double>* e) {
    cv::Mat m;
    try {
      m = cv::findEssentialMat(c1[i], c2[i], 1.0, cv::Point2d(0, 0), cv::RANSAC, 0.999, 1e-3);
    } catch (const cv::Exception&) {
      return 0;
    }
    return StackedErrors(m, problems[i].e_true, false, e);
  }));
}

void BenchEightPoint(int count, double noise, double tolerance, uint64_t seed, std::vector<MethodResult>* out) {
  const std::vector<RelativeProblem> problems = MakeRelativeProblems(count, 8, false, noise, seed + 1);
  std::vector<opengv::bearingVectors_t> b1(count), b2(count);
  std::vector<std::vector<cv::Point2d>> c1(count), c2(count);
  for (int i = 0; i < count; ++i) {
    for (int k = 0; k < 8; ++k) {
      b1[i].push_back(problems[i].ref[k].homogeneous().normalized());
      b2[i].push_back(problems[i].cur[k].homogeneous().normalized());
      c1[i].emplace_back(problems[i].ref[k].x(), problems[i].ref[k].y());
      c2[i].emplace_back(problems[i].cur[k].x(), problems[i].cur[k].y());
    }
  }
  const std::vector<int> indices = {0, 1, 2, 3, 4, 5, 6, 7};
  const std::string name = "8-point E/F";
  out->push_back(Run(name, "marrt SolveEssential8pt (Hartley)", count, tolerance, [&](int i, std::vector<double>* e) {
    Eigen::Matrix3d m;
    if (!SolveEssential8pt(problems[i].ref, problems[i].cur, &m)) return 0;
    e->push_back(EssentialDistance(m, problems[i].e_true));
    return 1;
  }));
  out->push_back(Run(name, "marrt SolveFundamental8pt", count, tolerance, [&](int i, std::vector<double>* e) {
    Eigen::Matrix3d m;
    if (!SolveFundamental8pt(problems[i].ref, problems[i].cur, &m)) return 0;
    e->push_back(EssentialDistance(m, problems[i].e_true));  // F = E in normalised coordinates
    return 1;
  }));
  out->push_back(Run(name, "OpenGV eightpt", count, tolerance, [&](int i, std::vector<double>* e) {
    const opengv::relative_pose::CentralRelativeAdapter adapter(b1[i], b2[i]);
    const opengv::essential_t m = opengv::relative_pose::eightpt(adapter, indices);
    e->push_back(OpengvEssentialError(m, problems[i].e_true));
    return 1;
  }));
  out->push_back(Run(name, "OpenCV findFundamentalMat 8POINT", count, tolerance, [&](int i, std::vector<double>* e) {
    cv::Mat m;
    try {
      m = cv::findFundamentalMat(c1[i], c2[i], cv::FM_8POINT);
    } catch (const cv::Exception&) {
      return 0;
    }
    return StackedErrors(m, problems[i].e_true, false, e);
  }));
}

void BenchHomography(int count, double noise, double tolerance, uint64_t seed, std::vector<MethodResult>* out) {
  const std::vector<RelativeProblem> problems = MakeRelativeProblems(count, 4, true, noise, seed + 2);
  std::vector<std::vector<cv::Point2f>> f1(count), f2(count);
  std::vector<std::vector<cv::Point2d>> c1(count), c2(count);
  for (int i = 0; i < count; ++i) {
    for (int k = 0; k < 4; ++k) {
      f1[i].emplace_back(problems[i].ref[k].x(), problems[i].ref[k].y());
      f2[i].emplace_back(problems[i].cur[k].x(), problems[i].cur[k].y());
      c1[i].emplace_back(problems[i].ref[k].x(), problems[i].ref[k].y());
      c2[i].emplace_back(problems[i].cur[k].x(), problems[i].cur[k].y());
    }
  }
  const std::string name = "4-point H";
  out->push_back(Run(name, "marrt SolveHomography4pt (DLT)", count, tolerance, [&](int i, std::vector<double>* e) {
    Eigen::Matrix3d h;
    if (!SolveHomography4pt(problems[i].ref, problems[i].cur, &h)) return 0;
    e->push_back(EssentialDistance(h, problems[i].h_true));
    return 1;
  }));
  out->push_back(Run(name, "OpenCV getPerspectiveTransform", count, tolerance, [&](int i, std::vector<double>* e) {
    cv::Mat m;
    try {
      m = cv::getPerspectiveTransform(f1[i], f2[i]);
    } catch (const cv::Exception&) {
      return 0;
    }
    return StackedErrors(m, problems[i].h_true, false, e);
  }));
  out->push_back(Run(name, "OpenCV findHomography (LS)", count, tolerance, [&](int i, std::vector<double>* e) {
    cv::Mat m;
    try {
      m = cv::findHomography(c1[i], c2[i], 0);
    } catch (const cv::Exception&) {
      return 0;
    }
    return StackedErrors(m, problems[i].h_true, false, e);
  }));
}

void BenchP3p(int count, double noise, double tolerance, uint64_t seed, std::vector<MethodResult>* out) {
  const std::vector<AbsoluteProblem> problems = MakeAbsoluteProblems(count, noise, seed + 3);
  std::vector<std::array<Eigen::Vector3d, 3>> bearings(count), points(count);
  std::vector<opengv::bearingVectors_t> gb(count);
  std::vector<opengv::points_t> gp(count);
  std::vector<std::vector<cv::Point3d>> c3(count);
  std::vector<std::vector<cv::Point2d>> c2(count);
  for (int i = 0; i < count; ++i) {
    const auto& s = problems[i].scene;
    for (int k = 0; k < 3; ++k) {
      bearings[i][k] = s.xy[k].homogeneous();
      points[i][k] = s.points_world[k];
      gb[i].push_back(bearings[i][k].normalized());
      gp[i].push_back(points[i][k]);
      c3[i].emplace_back(points[i][k].x(), points[i][k].y(), points[i][k].z());
      c2[i].emplace_back(s.xy[k].x(), s.xy[k].y());
    }
  }
  const std::vector<int> indices = {0, 1, 2};
  // OpenGV returns [R t] with R = world_from_cam rotation and t the camera centre in the world.
  const auto opengv_errors = [&](const opengv::transformations_t& ts, int i, std::vector<double>* e) {
    for (const auto& t : ts) {
      const Eigen::Matrix3d r = t.leftCols<3>().transpose();
      const Rigid3d cam_from_world(r, -r * t.col(3));
      e->push_back(PoseError(cam_from_world, problems[i].scene.cam_from_world));
    }
    return static_cast<int>(ts.size());
  };
  const std::string name = "P3P";
  out->push_back(Run(name, "marrt SolveP3p (Lambda Twist)", count, tolerance, [&](int i, std::vector<double>* e) {
    P3pSolutions s;
    const int n = SolveP3p(bearings[i], points[i], &s);
    for (int k = 0; k < n; ++k) e->push_back(PoseError(s[k], problems[i].scene.cam_from_world));
    return n;
  }));
  out->push_back(Run(name, "OpenGV p3p_kneip", count, tolerance, [&](int i, std::vector<double>* e) {
    const opengv::absolute_pose::CentralAbsoluteAdapter adapter(gb[i], gp[i]);
    return opengv_errors(opengv::absolute_pose::p3p_kneip(adapter, indices), i, e);
  }));
  out->push_back(Run(name, "OpenGV p3p_gao", count, tolerance, [&](int i, std::vector<double>* e) {
    const opengv::absolute_pose::CentralAbsoluteAdapter adapter(gb[i], gp[i]);
    return opengv_errors(opengv::absolute_pose::p3p_gao(adapter, indices), i, e);
  }));
  const cv::Matx33d k_identity = cv::Matx33d::eye();
  out->push_back(Run(name, "OpenCV solveP3P (P3P)", count, tolerance, [&](int i, std::vector<double>* e) {
    std::vector<cv::Mat> rvecs, tvecs;
    try {
      cv::solveP3P(c3[i], c2[i], k_identity, cv::noArray(), rvecs, tvecs, cv::SOLVEPNP_P3P);
    } catch (const cv::Exception&) {
      return 0;
    }
    for (size_t k = 0; k < rvecs.size(); ++k) {
      cv::Mat r_cv;
      cv::Rodrigues(rvecs[k], r_cv);
      Eigen::Matrix3d r;
      Eigen::Vector3d t;
      cv::cv2eigen(r_cv, r);
      cv::cv2eigen(tvecs[k], t);
      e->push_back(PoseError(Rigid3d(r, t), problems[i].scene.cam_from_world));
    }
    return static_cast<int>(rvecs.size());
  }));
}

// ---------------------------------------------------------------------------------------------
// Report.

std::string Table(const std::vector<MethodResult>& results, int count, uint64_t seed, double noise, double tolerance) {
  std::string text = absl::StrFormat(
      "marrt-bench solvers: %d problems per solver, seed %d, noise %.2f px (f = 500 px), found = best solution "
      "within %.0e\n(shared machine: timings are noisy, compare the ratios of one run)\n\n",
      count, seed, noise, tolerance);
  absl::StrAppend(&text, absl::StrFormat("%-12s %-36s %10s %9s %10s %8s %11s %6s\n", "problem", "method", "median us",
                                         "p90 us", "vs marrt", "found", "median err", "sols"));
  std::string last;
  for (const MethodResult& r : results) {
    const bool first = r.problem != last;
    if (first && !last.empty()) absl::StrAppend(&text, "\n");
    last = r.problem;
    absl::StrAppend(&text,
                    absl::StrFormat("%-12s %-36s %10.2f %9.2f %9.2fx %7.2f%% %11.1e %6.2f\n", first ? r.problem : "",
                                    r.method, r.median_us, r.p90_us, r.ratio, 100.0 * r.found / r.us.size(),
                                    Percentile(r.best_errors, 0.5), static_cast<double>(r.solutions) / r.us.size()));
  }
  absl::StrAppend(&text,
                  "\nvs marrt: the method's median time / marrt's median time on the same problems "
                  "(> 1: marrt is faster).\n");
  return text;
}

std::string Json(const std::vector<MethodResult>& results, int count, uint64_t seed, double noise, double tolerance) {
  std::string json = absl::StrFormat(
      "{\n  \"benchmark\": \"solvers\",\n  \"problems\": %d,\n  \"seed\": %d,\n  \"noise_px\": %g,\n"
      "  \"tolerance\": %g,\n  \"results\": [\n",
      count, seed, noise, tolerance);
  for (size_t k = 0; k < results.size(); ++k) {
    const MethodResult& r = results[k];
    const double median_error = Percentile(r.best_errors, 0.5);
    absl::StrAppend(
        &json,
        absl::StrFormat("    {\"problem\": \"%s\", \"method\": \"%s\", \"median_us\": %.4f, "
                        "\"p90_us\": %.4f, \"ratio_vs_marrt\": %.4f, \"found_fraction\": %.5f, "
                        "\"median_error\": %s, \"mean_solutions\": %.4f}%s\n",
                        r.problem, r.method, r.median_us, r.p90_us, r.ratio, static_cast<double>(r.found) / r.us.size(),
                        std::isfinite(median_error) ? absl::StrFormat("%.4g", median_error) : "null",
                        static_cast<double>(r.solutions) / r.us.size(), k + 1 < results.size() ? "," : ""));
  }
  absl::StrAppend(&json, "  ]\n}\n");
  return json;
}

int Fail(const std::string& message) {
  std::fprintf(stderr, "marrt-bench solvers: %s\n\n%s", message.c_str(), kUsage);
  return 2;
}

int RunSolvers(int argc, char** argv) {
  int count = 2000;
  uint64_t seed = 1;
  double noise = 0.0, tolerance = 1e-6;
  std::string json_path;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    if (flag == "--help" || flag == "-h") {
      std::printf("%s", kUsage);
      return 0;
    }
    if (i + 1 >= argc) return Fail(absl::StrCat(flag, " needs a value"));
    const char* value = argv[++i];
    bool ok = true;
    if (flag == "--problems") {
      ok = absl::SimpleAtoi(value, &count) && count >= 1;
    } else if (flag == "--seed") {
      ok = absl::SimpleAtoi(value, &seed);
    } else if (flag == "--noise-px") {
      ok = absl::SimpleAtod(value, &noise) && noise >= 0.0;
    } else if (flag == "--tolerance") {
      ok = absl::SimpleAtod(value, &tolerance) && tolerance > 0.0;
    } else if (flag == "--json") {
      json_path = value;
    } else {
      return Fail(absl::StrCat("unknown flag ", flag));
    }
    if (!ok) return Fail(absl::StrCat("bad value for ", flag, ": ", value));
  }
  cv::setNumThreads(1);
  std::vector<MethodResult> results;
  BenchFivePoint(count, noise, tolerance, seed, &results);
  BenchEightPoint(count, noise, tolerance, seed, &results);
  BenchHomography(count, noise, tolerance, seed, &results);
  BenchP3p(count, noise, tolerance, seed, &results);
  // Ratios against the first (marrt) method of each problem.
  double ours = 0.0;
  std::string problem;
  for (MethodResult& r : results) {
    if (r.problem != problem) problem = r.problem, ours = r.median_us;
    r.ratio = r.median_us / ours;
  }
  std::printf("%s", Table(results, count, seed, noise, tolerance).c_str());
  if (!json_path.empty()) {
    FILE* f = std::fopen(json_path.c_str(), "w");
    if (f == nullptr) return Fail(absl::StrCat("cannot write ", json_path));
    const std::string json = Json(results, count, seed, noise, tolerance);
    std::fwrite(json.data(), 1, json.size(), f);
    std::fclose(f);
  }
  return 0;
}

}  // namespace

MARRT_BENCH_COMMAND(solvers, "µs per minimal solve: 5-pt, 8-pt, 4-pt H, P3P vs OpenGV and OpenCV", RunSolvers);

}  // namespace marrt::bench
