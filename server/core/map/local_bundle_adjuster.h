// Local bundle adjustment (thesis 4.4.7 — the map's refinement; complexity 5.4: O(I·(K·P)) for I
// Levenberg–Marquardt iterations over K keyframes and the P points they observe, with the Schur
// complement eliminating the points): the newest keyframes' poses and the map points they
// observe are refined together on every keyframe observation's reprojection error under a
// robust (Cauchy) loss, with Ceres. The oldest keyframes of the window stay fixed: they hold the
// gauge (position, orientation and, for a monocular map, scale).
//
// It runs off the tracking thread: LocalBundleAdjuster takes a snapshot of the window at a
// keyframe and solves it on its own thread while tracking goes on; the pipeline collects the
// result at the next keyframe (waiting for it if it is not done), so results are applied at
// the same frame on every run.
#pragma once

#include <cstdint>
#include <optional>
#include <thread>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"
#include "server/core/map/map.h"
#include "server/core/util/rigid3.h"

namespace marrt {

struct LocalBundleAdjusterOptions {
  // On by default. The window's points keep every observation older keyframes made of them
  // (held fixed), as in ORB-SLAM's local bundle; without those it made trajectories worse.
  // Measured with `marrt-bench tracking` / tests/eval/real_data_test, ATE % of the path without
  // -> with (docs/tracking.md): KITTI 0.10 -> 0.04, Castle 0.33 -> 0.18; rendered paths (noise
  // 4) move by a few hundredths of a percent either way.
  bool enabled = true;
  int window_keyframes = 6;  // the newest keyframes adjusted...
  int fixed_keyframes = 2;   // ...of which the oldest this many stay fixed
  double loss_scale_px = 1.5;
  int max_iterations = 10;
  // The adjuster's thread runs this much nicer than the tracking thread (0..19; 0: the same), so
  // that on a busy machine frames are tracked first (util/thread_priority.h). A keyframe waits
  // for the previous adjustment, which has had a dozen frames' time to run.
  int thread_niceness = 5;
  absl::Status Check() const;
};

struct BundleObservation {
  int keyframe = 0;  // index into BundleProblem::cam_from_world
  uint64_t point_id = 0;
  Eigen::Vector2d xy;  // normalised, undistorted
};

struct BundleProblem {
  std::vector<uint64_t> keyframe_ids;
  std::vector<Rigid3d> cam_from_world;
  std::vector<bool> fixed;
  std::unordered_map<uint64_t, Eigen::Vector3d> points_world;
  std::vector<BundleObservation> observations;
  double focal_px = 500.0;  // to state the loss and the errors in pixels
};

struct BundleResult {
  bool usable = false;
  std::vector<uint64_t> keyframe_ids;
  std::vector<Rigid3d> cam_from_world;
  std::unordered_map<uint64_t, Eigen::Vector3d> points_world;
  double initial_rms_px = 0.0, final_rms_px = 0.0;
  int iterations = 0;
  int observations = 0;
  int64_t micros = 0;
};

// Solves one window (the pipeline runs it through LocalBundleAdjuster).
BundleResult AdjustBundle(const BundleProblem& problem, const LocalBundleAdjusterOptions& options);

// The newest window of `map`: its window_keyframes newest keyframes, the points two or more of
// them describe (one view leaves a point free to slide along its ray), and every observation of
// those points, in or before the window. Keyframes before the window and the window's oldest
// fixed_keyframes are held fixed. nullopt while the map has fixed_keyframes keyframes or fewer.
std::optional<BundleProblem> LocalBundleWindow(const Map& map, const LocalBundleAdjusterOptions& options,
                                               double focal_px);

// Applies a usable result to `map` (points that still exist, keyframes that are still kept) and
// returns the keyframes it moved, by id, with their new poses.
std::unordered_map<uint64_t, Rigid3d> ApplyBundle(const BundleResult& result, Map* map);

// The motion a usable result gives the window's newest keyframe, as a change of world frame:
// new_world_from_old_world = (its adjusted cam_from_world)⁻¹ · (its pose in `map` now). Call it
// before ApplyBundle. Tracking went on from that keyframe while the window was solved: the poses
// it took and the points it triangulated since, which the result does not hold, are consistent
// with the keyframe's old pose, and move with it (else the next PnP sees the adjusted points and
// the newer ones disagree by the correction, and drops good tracks as outliers). nullopt: not
// usable, or the keyframe has left the map.
std::optional<Rigid3d> NewestKeyframeCorrection(const BundleResult& result, const Map& map);

class LocalBundleAdjuster {
 public:
  explicit LocalBundleAdjuster(const LocalBundleAdjusterOptions& options);
  ~LocalBundleAdjuster();
  LocalBundleAdjuster(const LocalBundleAdjuster&) = delete;
  LocalBundleAdjuster& operator=(const LocalBundleAdjuster&) = delete;

  // Starts solving `problem` on the adjuster's thread. A job still running is waited for first
  // and its result is dropped (call Collect before).
  void Submit(BundleProblem problem);
  // The result of the last submitted job, waiting for it if it is still running; nullopt when
  // nothing was submitted since the last Collect.
  std::optional<BundleResult> Collect();
  // Drops any job (its result is discarded).
  void Cancel();

 private:
  void Run();

  const LocalBundleAdjusterOptions options_;
  absl::Mutex mu_;
  std::optional<BundleProblem> job_ ABSL_GUARDED_BY(mu_);
  std::optional<BundleResult> result_ ABSL_GUARDED_BY(mu_);
  bool running_ ABSL_GUARDED_BY(mu_) = false;
  bool stop_ ABSL_GUARDED_BY(mu_) = false;
  std::thread thread_;
};

}  // namespace marrt
