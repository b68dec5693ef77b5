// Timestamp association of an estimated trajectory with ground truth, as TUM's associate.py:
// every pair closer than a tolerance is a candidate and pairs are taken closest first, so each
// ground-truth and each estimated pose is used at most once. O((n + m) log(n + m) + k log k) for
// n, m poses and k candidate pairs.
#pragma once

#include <cstddef>
#include <vector>

#include "absl/status/statusor.h"
#include "server/core/util/trajectory_io.h"

namespace marrt::eval {

struct TimeMatch {
  size_t gt_index = 0;   // into the ground-truth trajectory
  size_t est_index = 0;  // into the estimated trajectory
};

// Matches sorted by ground-truth timestamp. Neither input needs to be sorted.
// InvalidArgument when max_time_diff_s is negative or not finite, or a timestamp is not finite.
absl::StatusOr<std::vector<TimeMatch>> AssociateByTimestamp(const Trajectory& gt, const Trajectory& est,
                                                            double max_time_diff_s);

}  // namespace marrt::eval
