#include "tools/eval/association.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "absl/strings/str_cat.h"

namespace marrt::eval {
namespace {

absl::Status CheckTimestamps(const Trajectory& trajectory, const char* name) {
  for (size_t i = 0; i < trajectory.size(); ++i) {
    if (!std::isfinite(trajectory[i].timestamp_s)) {
      return absl::InvalidArgumentError(absl::StrCat(name, " pose ", i, " has a non-finite timestamp"));
    }
  }
  return absl::OkStatus();
}

std::vector<size_t> OrderByTime(const Trajectory& trajectory) {
  std::vector<size_t> order(trajectory.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return trajectory[a].timestamp_s < trajectory[b].timestamp_s; });
  return order;
}

struct Candidate {
  double abs_dt;
  size_t gt_index;
  size_t est_index;
};

}  // namespace

absl::StatusOr<std::vector<TimeMatch>> AssociateByTimestamp(const Trajectory& gt, const Trajectory& est,
                                                            double max_time_diff_s) {
  if (!std::isfinite(max_time_diff_s) || max_time_diff_s < 0.0) {
    return absl::InvalidArgumentError(
        absl::StrCat("max_time_diff_s must be finite and non-negative, got ", max_time_diff_s));
  }
  if (absl::Status st = CheckTimestamps(gt, "ground-truth"); !st.ok()) return st;
  if (absl::Status st = CheckTimestamps(est, "estimated"); !st.ok()) return st;

  const std::vector<size_t> gt_order = OrderByTime(gt);
  std::vector<double> gt_times(gt_order.size());
  for (size_t k = 0; k < gt_order.size(); ++k) gt_times[k] = gt[gt_order[k]].timestamp_s;

  std::vector<Candidate> candidates;
  for (size_t e = 0; e < est.size(); ++e) {
    const double t = est[e].timestamp_s;
    auto it = std::lower_bound(gt_times.begin(), gt_times.end(), t - max_time_diff_s);
    for (; it != gt_times.end() && *it <= t + max_time_diff_s; ++it) {
      const size_t k = static_cast<size_t>(it - gt_times.begin());
      candidates.push_back({std::abs(*it - t), gt_order[k], e});
    }
  }
  // Closest first; ties by index so the result does not depend on the sort implementation.
  std::sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) {
    if (a.abs_dt != b.abs_dt) return a.abs_dt < b.abs_dt;
    if (a.gt_index != b.gt_index) return a.gt_index < b.gt_index;
    return a.est_index < b.est_index;
  });

  std::vector<bool> gt_used(gt.size(), false), est_used(est.size(), false);
  std::vector<TimeMatch> matches;
  for (const Candidate& c : candidates) {
    if (gt_used[c.gt_index] || est_used[c.est_index]) continue;
    gt_used[c.gt_index] = est_used[c.est_index] = true;
    matches.push_back({c.gt_index, c.est_index});
  }
  std::sort(matches.begin(), matches.end(), [&](const TimeMatch& a, const TimeMatch& b) {
    if (gt[a.gt_index].timestamp_s != gt[b.gt_index].timestamp_s) {
      return gt[a.gt_index].timestamp_s < gt[b.gt_index].timestamp_s;
    }
    return a.gt_index < b.gt_index;
  });
  return matches;
}

}  // namespace marrt::eval
