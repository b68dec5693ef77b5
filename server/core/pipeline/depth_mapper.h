// The session's dense depth (DeEst, thesis 4.5.1, register/depth_estimator.h) off the tracking
// thread. Every posed frame is kept for a while as a candidate second view; at a keyframe the
// candidate whose baseline gives the disparity closest to `target_disparity_px` at the scene's
// median depth (and runs across the optical axis) is paired with it, and the pair is matched on
// the mapper's own thread.
//
// Determinism: a job is collected exactly `collect_after_frames` frames after it was submitted
// (the tracking thread waits for it then if it has not finished), so what a frame sees does not
// depend on thread timing; the same input gives the same depth maps on every run. At 30 frames a
// second and the default of 2 frames the job has 66 ms, several times what DeEst takes.
// Rate: at most one job in flight; a keyframe while one runs, or within `every_n_keyframes`, has
// no depth job.
// Thread-safe only as used: AddFrame / Latest / Clear / Rescale on one (the tracking) thread.
#pragma once

#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/Core>

#include <opencv2/core.hpp>

#include "absl/status/statusor.h"

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"
#include "server/core/camera/camera_intrinsics.h"
#include "server/core/register/depth_estimator.h"
#include "server/core/util/rigid3.h"

namespace marrt {

struct DepthMapperOptions {
  DepthEstimatorOptions estimator;
  // Expected disparity (working pixels) at the scene's median depth for the chosen partner.
  double target_disparity_px = 16.0;
  double min_disparity_px = 4.0;  // partners below this expected disparity are not paired
  int history_frames = 45;        // posed frames kept as candidate second views
  int every_n_keyframes = 1;      // depth for every n-th keyframe
  int collect_after_frames = 2;   // see the header comment
  // A depth map is dropped when its depths disagree with the keyframe's map points (triangulated
  // over many views) by more than this median relative difference, over at least
  // `min_check_points` of them: a pair with a poor relative pose rectifies badly.
  double max_map_disagreement = 0.03;
  int min_check_points = 20;
  // The mapper's thread runs this much nicer than the tracking thread (0..19; 0: the same):
  // depth is background work (util/thread_priority.h).
  int thread_niceness = 5;

  absl::Status Check() const;
};

// A keyframe's depth with the pose it was computed at.
struct DepthKeyframe {
  KeyframeDepth depth;
  Rigid3d cam_from_world;  // the keyframe's
  uint64_t frame = 0;      // the keyframe's frame number (AddFrame calls)
  int64_t micros = 0;      // DeEst time on the mapper's thread
  std::string note;        // the pair, in words
};

// The median z of `points_world` in front of the camera (0: none).
double MedianDepth(const Rigid3d& cam_from_world, const std::vector<Eigen::Vector3d>& points_world);

class DepthMapper {
 public:
  DepthMapper(const CameraIntrinsics& camera, const DepthMapperOptions& options);
  ~DepthMapper();
  DepthMapper(const DepthMapper&) = delete;
  DepthMapper& operator=(const DepthMapper&) = delete;

  // One posed frame and the map points it sees (world frame). Returns the time the tracking
  // thread waited for a job collected now (microseconds) and sets `note` to what happened to
  // depth on this frame: the pair a keyframe's job uses, why a keyframe has none, or why a
  // finished depth map was dropped.
  int64_t AddFrame(const cv::Mat& gray, const Rigid3d& cam_from_world, const std::vector<Eigen::Vector3d>& points_world,
                   bool keyframe, std::string* note);

  // The newest collected depth keyframe, or null.
  std::shared_ptr<const DepthKeyframe> Latest() const { return latest_; }

  // A new world frame: the candidates, the latest depth and a job in flight are dropped.
  void Clear();
  // The map's lengths were multiplied by `factor` (SCal): the depth and the poses follow.
  void Rescale(double factor);

  int jobs_done() const { return jobs_done_; }

 private:
  struct Candidate {
    cv::Mat gray;
    Rigid3d cam_from_world;
  };
  struct Job {
    cv::Mat key_gray, other_gray;
    Rigid3d key_cam_from_world, other_from_key;
    std::vector<Eigen::Vector3d> points_key;  // the keyframe's map points, in its camera
    uint64_t frame = 0;
    std::string note;
  };

  void Run();
  // Waits for the job in flight and makes its depth the latest (when it succeeded).
  int64_t Collect(std::string* note);
  std::optional<Job> PickPair(const cv::Mat& gray, const Rigid3d& cam_from_world, double median_depth,
                              std::string* note) const;
  // OK, or why the depth map disagrees with the map points behind it.
  absl::Status CheckAgainstMap(const KeyframeDepth& depth, const std::vector<Eigen::Vector3d>& points_key) const;

  const CameraIntrinsics camera_;
  const DepthMapperOptions options_;
  const DepthEstimator estimator_;
  double working_focal_px_;

  // Tracking-thread state.
  std::deque<Candidate> history_;
  std::shared_ptr<const DepthKeyframe> latest_;
  uint64_t frames_ = 0;
  int keyframes_ = 0;
  std::optional<uint64_t> collect_at_;  // frame number at which the job in flight is collected
  double collect_scale_ = 1.0;          // rescaling that happened while it ran
  int jobs_done_ = 0;

  // Shared with the mapper's thread.
  absl::Mutex mu_;
  std::optional<Job> job_ ABSL_GUARDED_BY(mu_);                               // submitted, not yet taken
  std::optional<absl::StatusOr<DepthKeyframe>> result_ ABSL_GUARDED_BY(mu_);  // finished, not collected
  bool busy_ ABSL_GUARDED_BY(mu_) = false;
  bool stop_ ABSL_GUARDED_BY(mu_) = false;
  std::thread thread_;
};

}  // namespace marrt
