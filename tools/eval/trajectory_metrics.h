// Trajectory accuracy of an estimated camera path against ground truth, as the evaluator and the
// tests report it: the fraction of ground-truth frames that got a pose, the absolute trajectory
// error (ATE) of the camera centres after Sim(3) and after SE(3) Umeyama alignment, and the
// relative pose error (RPE) over a fixed frame step (Sturm et al., "A benchmark for the
// evaluation of RGB-D SLAM systems", IROS 2012). O(n log n) in the number of poses.
#pragma once

#include <limits>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "server/core/util/trajectory_io.h"

namespace marrt::eval {

struct TrajectoryEvalOptions {
  // An estimated pose matches the nearest unused ground-truth pose at most this far in time.
  double max_time_diff_s = 0.01;
  // RPE compares the motion from ground-truth frame i to frame i + rpe_delta (both matched).
  int rpe_delta = 1;

  absl::Status Check() const;
};

// Error statistics of a set of distances; NaN when the set is empty.
struct ErrorStats {
  double rmse = std::numeric_limits<double>::quiet_NaN();
  double median = std::numeric_limits<double>::quiet_NaN();
  double max = std::numeric_limits<double>::quiet_NaN();
};

// Every metric that could not be computed (too few matches, degenerate geometry) is NaN and
// `note` says why. Distances are in ground-truth units.
struct TrajectoryReport {
  int gt_frames = 0;
  int est_frames = 0;
  int matched = 0;
  double tracked_fraction = 0.0;  // matched / gt_frames

  ErrorStats ate_sim3;  // after est -> gt Sim(3) alignment of the camera centres
  ErrorStats ate_se3;   // after est -> gt SE(3) alignment (meaningful for metric estimates)
  double sim3_scale = std::numeric_limits<double>::quiet_NaN();  // gt units per est unit
  double path_length = 0.0;                                      // of the whole ground truth
  double ate_sim3_percent_of_path = std::numeric_limits<double>::quiet_NaN();

  // Orientation error after the one rotation that best aligns the estimated orientations to the
  // ground truth's (chordal L2 mean), degrees: what measures a camera that only turns, whose
  // centres do not move and leave the ATE above undefined.
  ErrorStats ate_rotation_deg;

  int rpe_delta = 1;
  int rpe_pairs = 0;
  double rpe_translation_rmse = std::numeric_limits<double>::quiet_NaN();  // est scaled by sim3_scale
  double rpe_rotation_rmse_deg = std::numeric_limits<double>::quiet_NaN();

  double max_time_diff_s = 0.0;
  std::string note;  // empty when every metric is present
};

// InvalidArgument for bad options, an empty ground truth or non-finite timestamps. An empty or
// unmatched estimate is not an error: the report says tracked_fraction 0 and why.
absl::StatusOr<TrajectoryReport> EvaluateTrajectory(const Trajectory& gt, const Trajectory& est,
                                                    const TrajectoryEvalOptions& options = {});

// One flat JSON object with the fields above (ate_sim3_rmse, ate_sim3_median, ...); non-finite
// numbers are written as null.
std::string ToJson(const TrajectoryReport& report);

}  // namespace marrt::eval
