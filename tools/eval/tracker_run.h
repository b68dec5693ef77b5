// One monocular tracker run over a sequence, as the speed and accuracy figures of thesis 5.3
// are computed from it (marrt-bench tracking, the real-data harness): each frame is fetched
// first (decoding, rendering: not timed), then handed to the tracker under a wall clock; poses,
// per-stage timings and states are kept per frame. Any tracker fits as a TrackFunction
// (tracker_adapters.h adapts marrt's TrackingPipeline and the OpenCV baseline).
// Also the order statistics the figures quote. O(frames) plus the tracker's own cost.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "absl/status/statusor.h"
#include "server/core/util/rigid3.h"
#include "server/core/util/timing.h"
#include "server/core/util/trajectory_io.h"

namespace marrt::eval {

// What a tracker says about one frame.
struct TrackedFrame {
  bool has_pose = false;
  Rigid3d world_from_cam;
  StageTimings timings;
  std::string state;
  std::string note;
  int tracked = 0;     // features carried over from the previous frame
  int inliers = 0;     // of the pose (initialisation or PnP)
  int map_points = 0;  // after this frame
  // Earlier frames posed anew on this frame: how many frames before this one, and the pose.
  struct Revision {
    int frames_back = 0;
    Rigid3d world_from_cam;
  };
  std::vector<Revision> revised;
};

using TrackFunction = std::function<TrackedFrame(const cv::Mat& gray, double timestamp_s)>;
// Frame `index` in grey, called in order 0, 1, ...; an error ends the run (OutOfRange: the end).
using FrameFunction = std::function<absl::StatusOr<cv::Mat>(int index)>;

struct TrackerRun {
  int frames = 0;
  // world_from_cam of every frame with a pose, at its timestamp: the newest pose of each frame
  // (a revision replaces the live pose, or poses a frame that had none live) ...
  Trajectory estimate;
  // ... and only the poses reported live, on the frame itself.
  Trajectory live_estimate;
  int revised_frames = 0;                         // frames whose pose a later frame revised
  std::vector<std::optional<Rigid3d>> poses;      // per frame: its newest pose, as in `estimate`
  std::vector<double> frame_ms;                   // wall time of each tracker call
  std::vector<StageTimings> stage_timings;        // per frame
  std::vector<bool> has_pose;                     // per frame
  std::vector<std::string> states, notes;         // per frame
  std::vector<int> tracked, inliers, map_points;  // per frame
  int first_pose_index = -1;
  double first_pose_time_s = -1.0;  // timestamp of the first frame with a pose, -1: none
};

// Runs `track` over frames [0, max_frames) (fewer when `frame` says OutOfRange first); another
// error from `frame` is returned.
absl::StatusOr<TrackerRun> RunTracker(const TrackFunction& track, const FrameFunction& frame,
                                      const std::function<double(int)>& timestamp, int max_frames);

// Order statistics of a set of durations in ms; percentiles by nearest rank (the p-th percentile
// of n values is the ceil(p/100 * n)-th smallest). NaN for an empty set.
struct TimeSummary {
  int count = 0;
  double median = 0.0, p90 = 0.0, p99 = 0.0, max = 0.0, mean = 0.0;
};
TimeSummary Summarize(std::vector<double> ms);

// Each stage that ran on at least one frame, in the order stages first appear: its
// statistics over the frames it ran on.
struct StageSummary {
  std::string stage;
  TimeSummary ms;
};
std::vector<StageSummary> SummarizeStages(const std::vector<StageTimings>& per_frame);

// The per-frame minimum over repeated runs of the same frames (the least disturbed measurement
// of each frame on a shared machine); the runs must have the same frame count.
std::vector<double> PerFrameMinimum(const std::vector<std::vector<double>>& runs);

}  // namespace marrt::eval
