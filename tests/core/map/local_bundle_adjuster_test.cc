// Local bundle adjustment (thesis 4.4.7) on a window with exact ground truth: perturbed poses and
// points converge back to observations that are exact, the fixed keyframes do not move, and the
// adjuster's own thread returns what the solver returns, and runs nicer than tracking.
#include "server/core/map/local_bundle_adjuster.h"

#include <chrono>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <thread>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "server/core/util/thread_priority.h"

namespace marrt {
namespace {

struct Window {
  BundleProblem problem;
  std::vector<Rigid3d> true_poses;
  std::unordered_map<uint64_t, Eigen::Vector3d> true_points;
};

Window MakeWindow(uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> noise(0.0, 1.0);
  Window w;
  for (int k = 0; k < 6; ++k) {  // cameras 0.2 apart along x, all looking along +z
    const Rigid3d world_from_cam(Eigen::Matrix3d(Eigen::AngleAxisd(0.02 * k, Eigen::Vector3d::UnitY())),
                                 Eigen::Vector3d(0.2 * k, 0.0, 0.0));
    w.true_poses.push_back(world_from_cam.Inverse());
    w.problem.keyframe_ids.push_back(10 + k);
    w.problem.fixed.push_back(k < 2);
  }
  for (uint64_t id = 1; id <= 150; ++id) {
    const Eigen::Vector3d x(3 * u(rng), 2 * u(rng), 6 + 2 * u(rng));
    w.true_points[id] = x;
    for (int k = 0; k < 6; ++k) {
      const Eigen::Vector3d c = w.true_poses[k] * x;
      w.problem.observations.push_back({k, id, c.hnormalized()});
    }
  }
  // The estimate: non-fixed poses and every point perturbed.
  for (int k = 0; k < 6; ++k) {
    Rigid3d pose = w.true_poses[k];
    if (k >= 2) {
      pose.rotation = pose.rotation *
                      Eigen::Quaterniond(Eigen::AngleAxisd(0.01, Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized()));
      pose.translation += 0.02 * Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    }
    w.problem.cam_from_world.push_back(pose);
  }
  for (const auto& [id, x] : w.true_points) {
    w.problem.points_world[id] = x + 0.03 * Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
  }
  return w;
}

TEST(LocalBundleAdjuster, PerturbedWindowConvergesToTheTruth) {
  const Window w = MakeWindow(3);
  LocalBundleAdjusterOptions options;
  options.max_iterations = 50;
  const BundleResult result = AdjustBundle(w.problem, options);
  ASSERT_TRUE(result.usable);
  EXPECT_GT(result.initial_rms_px, 5.0);
  EXPECT_LT(result.final_rms_px, 0.01);
  EXPECT_EQ(result.observations, 900);
  for (int k = 0; k < 6; ++k) {
    const double position_error =
        (result.cam_from_world[k].Inverse().translation - w.true_poses[k].Inverse().translation).norm();
    EXPECT_LT(position_error, 1e-3) << "keyframe " << k;
    if (k < 2) {
      EXPECT_EQ(position_error, 0.0) << "a fixed keyframe moved";
    }
  }
  double worst = 0.0;
  for (const auto& [id, x] : result.points_world) worst = std::max(worst, (x - w.true_points.at(id)).norm());
  EXPECT_LT(worst, 5e-3);
}

TEST(LocalBundleAdjuster, ItsThreadReturnsWhatTheSolverReturns) {
  const Window w = MakeWindow(4);
  const LocalBundleAdjusterOptions options;
  LocalBundleAdjuster adjuster(options);
  EXPECT_FALSE(adjuster.Collect().has_value());  // nothing submitted
  adjuster.Submit(w.problem);
  const std::optional<BundleResult> threaded = adjuster.Collect();
  ASSERT_TRUE(threaded.has_value());
  const BundleResult direct = AdjustBundle(w.problem, options);
  EXPECT_DOUBLE_EQ(threaded->final_rms_px, direct.final_rms_px);
  EXPECT_FALSE(adjuster.Collect().has_value());
  LocalBundleAdjusterOptions bad;
  bad.fixed_keyframes = 0;
  EXPECT_NE(bad.Check().message().find("bundle_adjustment.fixed_keyframes"), absl::string_view::npos);
}

// The niceness of every thread of this process, from /proc/self/task/*/stat (field 19).
std::multiset<int> ThreadNicenesses() {
  std::multiset<int> out;
  for (const auto& task : std::filesystem::directory_iterator("/proc/self/task")) {
    std::ifstream file(task.path() / "stat");
    std::string stat;
    std::getline(file, stat);
    std::istringstream after_name(stat.substr(stat.rfind(')') + 2));
    std::string field;
    for (int k = 3; k <= 19 && after_name >> field; ++k) {
    }
    out.insert(std::stoi(field));
  }
  return out;
}

TEST(LocalBundleAdjuster, ItsThreadRunsNicerThanTracking) {
  const int base = ThisThreadNiceness();
  if (base > 14) GTEST_SKIP() << "this test runs at niceness " << base;
  LocalBundleAdjusterOptions options;
  ASSERT_EQ(options.thread_niceness, 5);
  const size_t before = ThreadNicenesses().count(base + 5);
  LocalBundleAdjuster adjuster(options);
  // The thread lowers its priority as it starts: wait for it, a bounded while.
  size_t after = before;
  for (int i = 0; i < 200 && after == before; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    after = ThreadNicenesses().count(base + 5);
  }
  EXPECT_EQ(after, before + 1);
  EXPECT_EQ(ThisThreadNiceness(), base);
  options.thread_niceness = 20;
  EXPECT_NE(options.Check().message().find("bundle_adjustment.thread_niceness"), absl::string_view::npos);
}

}  // namespace
}  // namespace marrt
