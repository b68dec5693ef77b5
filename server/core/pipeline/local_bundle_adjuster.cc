#include "server/core/pipeline/local_bundle_adjuster.h"

#include <chrono>
#include <cmath>

#include <ceres/ceres.h>

#include "server/core/understand/solvers/reprojection_residual.h"
#include "server/core/util/field_error.h"

namespace marrt {
namespace {

struct BundleCost {
  Eigen::Vector2d xy;
  template <typename T>
  bool operator()(const T* q_wxyz, const T* t, const T* point, T* residual) const {
    ReprojectionResidual(q_wxyz, t, point, xy, residual);
    return true;
  }
};

double RmsPx(const std::vector<BundleObservation>& observations, const std::vector<std::array<double, 7>>& poses,
             const std::unordered_map<uint64_t, Eigen::Vector3d>& points, double focal_px) {
  double sum = 0.0;
  for (const BundleObservation& o : observations) {
    double r[2];
    ReprojectionResidual(poses[o.keyframe].data(), poses[o.keyframe].data() + 4, points.at(o.point_id).data(), o.xy, r);
    sum += r[0] * r[0] + r[1] * r[1];
  }
  return observations.empty() ? 0.0 : focal_px * std::sqrt(sum / observations.size());
}

}  // namespace

absl::Status LocalBundleAdjusterOptions::Check() const {
  if (window_keyframes < 2) return InvalidField("bundle_adjustment.window_keyframes", "must be at least 2");
  if (fixed_keyframes < 1 || fixed_keyframes >= window_keyframes) {
    return InvalidField("bundle_adjustment.fixed_keyframes", "must lie in [1, window_keyframes)");
  }
  if (!(loss_scale_px > 0.0)) return InvalidField("bundle_adjustment.loss_scale_px", "must be positive");
  if (max_iterations < 1) return InvalidField("bundle_adjustment.max_iterations", "must be at least 1");
  return absl::OkStatus();
}

BundleResult AdjustBundle(const BundleProblem& problem, const LocalBundleAdjusterOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  BundleResult result;
  result.keyframe_ids = problem.keyframe_ids;
  result.points_world = problem.points_world;
  std::vector<std::array<double, 7>> poses(problem.cam_from_world.size());  // w x y z | tx ty tz
  for (size_t k = 0; k < poses.size(); ++k) {
    const Eigen::Quaterniond q = problem.cam_from_world[k].rotation.normalized();
    const Eigen::Vector3d& t = problem.cam_from_world[k].translation;
    poses[k] = {q.w(), q.x(), q.y(), q.z(), t.x(), t.y(), t.z()};
  }
  ceres::Problem ceres_problem;
  std::vector<bool> used(poses.size(), false);
  for (const BundleObservation& o : problem.observations) {
    auto point = result.points_world.find(o.point_id);
    if (point == result.points_world.end()) continue;
    ceres_problem.AddResidualBlock(new ceres::AutoDiffCostFunction<BundleCost, 2, 4, 3, 3>(new BundleCost{o.xy}),
                                   new ceres::CauchyLoss(options.loss_scale_px / problem.focal_px),
                                   poses[o.keyframe].data(), poses[o.keyframe].data() + 4, point->second.data());
    used[o.keyframe] = true;
    ++result.observations;
  }
  for (size_t k = 0; k < poses.size(); ++k) {
    if (!used[k]) continue;
    ceres_problem.SetManifold(poses[k].data(), new ceres::QuaternionManifold());
    if (problem.fixed[k]) {
      ceres_problem.SetParameterBlockConstant(poses[k].data());
      ceres_problem.SetParameterBlockConstant(poses[k].data() + 4);
    }
  }
  result.initial_rms_px = RmsPx(problem.observations, poses, result.points_world, problem.focal_px);
  if (result.observations > 0) {
    ceres::Solver::Options solver;
    solver.linear_solver_type = ceres::SPARSE_SCHUR;
    solver.max_num_iterations = options.max_iterations;
    solver.num_threads = 1;
    solver.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(solver, &ceres_problem, &summary);
    result.usable = summary.IsSolutionUsable() && summary.final_cost <= summary.initial_cost;
    result.iterations = static_cast<int>(summary.iterations.size());
  }
  for (const auto& pose : poses) {
    result.cam_from_world.emplace_back(Eigen::Quaterniond(pose[0], pose[1], pose[2], pose[3]).normalized(),
                                       Eigen::Vector3d(pose[4], pose[5], pose[6]));
  }
  result.final_rms_px = RmsPx(problem.observations, poses, result.points_world, problem.focal_px);
  result.micros =
      std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now() - start).count();
  return result;
}

LocalBundleAdjuster::LocalBundleAdjuster(const LocalBundleAdjusterOptions& options) : options_(options) {
  thread_ = std::thread([this] { Run(); });
}

LocalBundleAdjuster::~LocalBundleAdjuster() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void LocalBundleAdjuster::Submit(BundleProblem problem) {
  std::unique_lock<std::mutex> lock(mu_);
  cv_.wait(lock, [&] { return !running_ && !job_; });
  result_.reset();
  job_ = std::move(problem);
  running_ = true;
  cv_.notify_all();
}

std::optional<BundleResult> LocalBundleAdjuster::Collect() {
  std::unique_lock<std::mutex> lock(mu_);
  cv_.wait(lock, [&] { return !running_; });
  return std::exchange(result_, std::nullopt);
}

void LocalBundleAdjuster::Cancel() { Collect(); }

void LocalBundleAdjuster::Run() {
  for (;;) {
    BundleProblem problem;
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait(lock, [&] { return stop_ || job_.has_value(); });
      if (stop_) return;
      problem = std::move(*job_);
      job_.reset();
    }
    BundleResult result = AdjustBundle(problem, options_);
    {
      std::lock_guard<std::mutex> lock(mu_);
      result_ = std::move(result);
      running_ = false;
    }
    cv_.notify_all();
  }
}

}  // namespace marrt
