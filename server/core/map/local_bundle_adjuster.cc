#include "server/core/map/local_bundle_adjuster.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <utility>

#include <ceres/ceres.h>
#include <glog/logging.h>

#include "server/core/understand/solvers/reprojection_residual.h"
#include "server/core/util/field_error.h"
#include "server/core/util/thread_priority.h"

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
  if (thread_niceness < 0 || thread_niceness > 19) {
    return InvalidField("bundle_adjustment.thread_niceness", "must lie in [0, 19]");
  }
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

std::optional<BundleProblem> LocalBundleWindow(const Map& map, const LocalBundleAdjusterOptions& options,
                                               double focal_px) {
  // Without the observations before the window the points refit to the window's short
  // baselines: KITTI 0.10 -> 0.09 % and Castle 0.33 -> 0.39 % of the path, against 0.04 % and
  // 0.18 % with them (ORB-SLAM's local bundle keeps them too).
  const std::deque<Keyframe>& keyframes = map.keyframes();
  if (static_cast<int>(keyframes.size()) <= options.fixed_keyframes) return std::nullopt;
  const size_t first = keyframes.size() > static_cast<size_t>(options.window_keyframes)
                           ? keyframes.size() - options.window_keyframes
                           : 0;
  std::unordered_map<uint64_t, int> views;
  for (size_t k = first; k < keyframes.size(); ++k) {
    for (uint64_t id : keyframes[k].point_ids) ++views[id];
  }
  const Map::PointTable& points_world = map.points_world();
  BundleProblem problem;
  problem.focal_px = focal_px;
  for (size_t k = 0; k < keyframes.size(); ++k) {
    const Keyframe& keyframe = keyframes[k];
    const int index = static_cast<int>(problem.keyframe_ids.size());
    const size_t before = problem.observations.size();
    for (size_t i = 0; i < keyframe.point_ids.size(); ++i) {
      const auto seen = views.find(keyframe.point_ids[i]);
      if (seen == views.end() || seen->second < 2) continue;
      const auto point = points_world.find(seen->first);
      if (point == points_world.end()) continue;
      problem.points_world.emplace(point->first, point->second);
      problem.observations.push_back({index, point->first, keyframe.xy[i]});
    }
    if (problem.observations.size() == before) continue;
    problem.keyframe_ids.push_back(keyframe.id);
    problem.cam_from_world.push_back(keyframe.cam_from_world);
    problem.fixed.push_back(k < first + options.fixed_keyframes);
  }
  return problem;
}

std::unordered_map<uint64_t, Rigid3d> ApplyBundle(const BundleResult& result, Map* map) {
  std::unordered_map<uint64_t, Rigid3d> moved;
  if (!result.usable) return moved;
  for (const auto& [id, x] : result.points_world) map->MovePoint(id, x);
  for (size_t k = 0; k < result.keyframe_ids.size(); ++k) {
    if (Keyframe* keyframe = map->FindKeyframe(result.keyframe_ids[k])) {
      keyframe->cam_from_world = result.cam_from_world[k];
      moved[keyframe->id] = result.cam_from_world[k];
    }
  }
  return moved;
}

std::optional<Rigid3d> NewestKeyframeCorrection(const BundleResult& result, const Map& map) {
  if (!result.usable || result.keyframe_ids.empty()) return std::nullopt;
  const auto newest = std::max_element(result.keyframe_ids.begin(), result.keyframe_ids.end());
  const Keyframe* keyframe = map.FindKeyframe(*newest);
  if (keyframe == nullptr) return std::nullopt;
  const Rigid3d& adjusted = result.cam_from_world[newest - result.keyframe_ids.begin()];
  return adjusted.Inverse() * keyframe->cam_from_world;
}

LocalBundleAdjuster::LocalBundleAdjuster(const LocalBundleAdjusterOptions& options) : options_(options) {
  thread_ = std::thread([this] { Run(); });
}

LocalBundleAdjuster::~LocalBundleAdjuster() {
  {
    absl::MutexLock lock(&mu_);
    stop_ = true;
  }
  thread_.join();
}

void LocalBundleAdjuster::Submit(BundleProblem problem) {
  absl::MutexLock lock(&mu_);
  mu_.Await(absl::Condition(
      +[](LocalBundleAdjuster* a) ABSL_EXCLUSIVE_LOCKS_REQUIRED(a->mu_) { return !a->running_ && !a->job_; }, this));
  result_.reset();
  job_ = std::move(problem);
  running_ = true;
}

std::optional<BundleResult> LocalBundleAdjuster::Collect() {
  absl::MutexLock lock(&mu_);
  mu_.Await(absl::Condition(
      +[](LocalBundleAdjuster* a) ABSL_EXCLUSIVE_LOCKS_REQUIRED(a->mu_) { return !a->running_; }, this));
  return std::exchange(result_, std::nullopt);
}

void LocalBundleAdjuster::Cancel() { Collect(); }

void LocalBundleAdjuster::Run() {
  if (absl::Status st = LowerThisThreadPriority(options_.thread_niceness); !st.ok()) {
    LOG(WARNING) << "local bundle adjustment runs at tracking's priority: " << st.message();
  }
  for (;;) {
    BundleProblem problem;
    {
      absl::MutexLock lock(&mu_);
      mu_.Await(absl::Condition(
          +[](LocalBundleAdjuster* a) ABSL_EXCLUSIVE_LOCKS_REQUIRED(a->mu_) { return a->stop_ || a->job_.has_value(); },
          this));
      if (stop_) return;
      problem = std::move(*job_);
      job_.reset();
    }
    BundleResult result = AdjustBundle(problem, options_);
    absl::MutexLock lock(&mu_);
    result_ = std::move(result);
    running_ = false;
  }
}

}  // namespace marrt
