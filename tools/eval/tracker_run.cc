#include "tools/eval/tracker_run.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <optional>

#include "absl/strings/str_cat.h"

namespace marrt::eval {

absl::StatusOr<TrackerRun> RunTracker(const TrackFunction& track, const FrameFunction& frame,
                                      const std::function<double(int)>& timestamp, int max_frames) {
  TrackerRun run;
  std::vector<std::optional<Rigid3d>> newest;  // per frame
  std::vector<double> times;
  std::vector<bool> revised;
  for (int i = 0; i < max_frames; ++i) {
    absl::StatusOr<cv::Mat> gray = frame(i);
    if (!gray.ok()) {
      if (absl::IsOutOfRange(gray.status())) break;
      return gray.status();
    }
    const double t = timestamp(i);
    const Stopwatch watch;
    TrackedFrame out = track(*gray, t);
    run.frame_ms.push_back(watch.ElapsedMicros() / 1000.0);
    ++run.frames;
    run.has_pose.push_back(out.has_pose);
    run.tracked.push_back(out.tracked);
    run.inliers.push_back(out.inliers);
    run.map_points.push_back(out.map_points);
    run.stage_timings.push_back(std::move(out.timings));
    run.states.push_back(std::move(out.state));
    run.notes.push_back(std::move(out.note));
    times.push_back(t);
    newest.emplace_back();
    revised.push_back(false);
    if (out.has_pose) {
      newest.back() = out.world_from_cam;
      run.live_estimate.push_back({t, out.world_from_cam});
      if (run.first_pose_index < 0) {
        run.first_pose_index = i;
        run.first_pose_time_s = t;
      }
    }
    for (const TrackedFrame::Revision& r : out.revised) {
      const int k = i - r.frames_back;
      if (r.frames_back <= 0 || k < 0) continue;
      newest[k] = r.world_from_cam;
      revised[k] = true;
    }
  }
  for (size_t k = 0; k < newest.size(); ++k) {
    if (newest[k]) run.estimate.push_back({times[k], *newest[k]});
    run.revised_frames += revised[k];
  }
  run.poses = std::move(newest);
  return run;
}

TimeSummary Summarize(std::vector<double> ms) {
  TimeSummary s;
  s.count = static_cast<int>(ms.size());
  if (ms.empty()) {
    s.median = s.p90 = s.p99 = s.max = s.mean = std::numeric_limits<double>::quiet_NaN();
    return s;
  }
  std::sort(ms.begin(), ms.end());
  const auto rank = [&](double p) {
    const size_t k = static_cast<size_t>(std::ceil(p / 100.0 * ms.size()));
    return ms[std::clamp<size_t>(k, 1, ms.size()) - 1];
  };
  s.median = rank(50.0);
  s.p90 = rank(90.0);
  s.p99 = rank(99.0);
  s.max = ms.back();
  s.mean = std::accumulate(ms.begin(), ms.end(), 0.0) / ms.size();
  return s;
}

std::vector<StageSummary> SummarizeStages(const std::vector<StageTimings>& per_frame) {
  std::vector<std::string> order;
  std::vector<std::vector<double>> values;
  for (const StageTimings& frame : per_frame) {
    for (const StageTiming& st : frame.entries()) {
      auto it = std::find(order.begin(), order.end(), st.stage);
      if (it == order.end()) {
        order.push_back(st.stage);
        values.emplace_back();
        it = order.end() - 1;
      }
      values[it - order.begin()].push_back(st.micros / 1000.0);
    }
  }
  std::vector<StageSummary> out;
  for (size_t k = 0; k < order.size(); ++k) out.push_back({order[k], Summarize(values[k])});
  return out;
}

std::vector<double> PerFrameMinimum(const std::vector<std::vector<double>>& runs) {
  if (runs.empty()) return {};
  std::vector<double> out = runs.front();
  for (const std::vector<double>& r : runs) {
    for (size_t i = 0; i < out.size() && i < r.size(); ++i) out[i] = std::min(out[i], r[i]);
  }
  return out;
}

}  // namespace marrt::eval
