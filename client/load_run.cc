#include "client/load_run.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <mutex>
#include <thread>

#include <unistd.h>

#include "absl/strings/str_cat.h"
#include "client/process_usage.h"
#include "client/track_client.h"
#include "server/core/util/median.h"
#include "server/core/util/status_macros.h"
#include "tools/eval/trajectory_metrics.h"

namespace marrt::client {
namespace {

// The q-quantile (nearest rank) of `values`; 0 for none.
double Quantile(std::vector<double> values, double q) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const auto rank = static_cast<size_t>(std::ceil(q * static_cast<double>(values.size())));
  return values[std::clamp<size_t>(rank, 1, values.size()) - 1];
}

bool IsFrameAnswer(const v1::TrackResponse& r) {
  return !r.has_started() && !r.has_control() && r.state() != v1::TRACKING_STATE_UNSPECIFIED;
}

// Counts one frame answer of the measured time into `load`.
void CountMeasured(const v1::TrackResponse& r, SessionLoad* load) {
  ++load->measured;
  if (r.has_pose()) {
    ++load->posed;
  } else if (r.state() == v1::TRACKING_STATE_DROPPED) {
    ++(r.drop_reason() == v1::DROP_REASON_SUPERSEDED ? load->superseded : load->dropped_other);
  } else if (r.state() == v1::TRACKING_STATE_LOST) {
    ++load->lost;
  } else {
    ++load->not_posed_other;
  }
  if (r.keyframe()) ++load->keyframes;
  if (r.state() != v1::TRACKING_STATE_DROPPED) {
    for (const v1::StageTiming& t : r.timings()) load->stage_ms[t.stage()].push_back(t.micros() / 1000.0);
  }
}

// One session: streams the clip and fills `load` (from the reading thread of its TrackClient).
// Which frames one session sends and which of them are measured.
struct SessionPlan {
  std::chrono::steady_clock::time_point start_at;
  int frames = 0;          // sent in all
  int first_measured = 0;  // frames before it are its warm-up (or sent before all sessions ran)
};

void RunSession(std::shared_ptr<const EncodedClip> clip, const LoadOptions& options, SessionPlan plan,
                SessionLoad* load) {
  std::this_thread::sleep_until(plan.start_at);
  ConnectionOptions connection = options.connection;
  connection.own_connection = true;
  absl::StatusOr<std::shared_ptr<grpc::Channel>> channel = Connect(connection);
  if (!channel.ok()) {
    load->error = std::string(channel.status().message());
    return;
  }
  TrackClientOptions track;
  track.fps = options.fps;
  track.depth = options.depth;
  track.composite = options.composite;
  if (options.composite) {
    // A cube on an anchor tapped at the image centre, as a user would place one.
    v1::VirtualModel cube;
    cube.set_model_id("cube");
    cube.set_primitive(v1::PRIMITIVE_CUBE);
    cube.set_anchor_id("tap");
    cube.set_scale(0.3);
    track.models.push_back(cube);
    track.tap = std::make_pair(0.5 * clip->camera().width, 0.5 * clip->camera().height);
  }
  const int warmup = plan.first_measured;
  bool started = false;
  std::map<uint64_t, bool> posed_by_sequence;  // measured frames: had a pose
  Trajectory live;
  ClipSource source(clip, plan.frames, options.fps);
  TrackClient client(*channel, track);
  absl::StatusOr<StreamSummary> summary = client.Run(&source, clip->camera(), [&](const v1::TrackResponse& r) {
    if (r.has_started()) started = true;
    if (!IsFrameAnswer(r)) return;
    if (r.has_pose()) {
      const auto& t = r.world_from_cam().translation();
      const auto& q = r.world_from_cam().rotation();
      live.push_back({r.timestamp_s(),
                      Rigid3d(Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z()), Eigen::Vector3d(t.x(), t.y(), t.z()))});
    }
    if (r.client_sequence() < static_cast<uint64_t>(warmup)) return;
    posed_by_sequence[r.client_sequence()] = r.has_pose();
    CountMeasured(r, load);
  });
  if (!summary.ok()) {
    load->error = std::string(summary.status().message());
    // Refused at the open (at capacity), not failed after it started.
    load->refused = !started && summary.status().code() == absl::StatusCode::kResourceExhausted;
    return;
  }
  load->session_id = summary->session_id;
  load->sent = summary->frames_sent;
  load->answered = summary->frame_responses;
  std::vector<double> posed_latency;
  for (const auto& latency : summary->latencies) {
    auto it = posed_by_sequence.find(latency.client_sequence);
    if (it != posed_by_sequence.end() && it->second) posed_latency.push_back(latency.ms);
  }
  load->latency_p50_ms = Quantile(posed_latency, 0.5);
  load->latency_p99_ms = Quantile(posed_latency, 0.99);
  const double measured_s = options.seconds - options.warmup_s;
  load->posed_fps = load->posed / measured_s;
  load->ate_percent = std::numeric_limits<double>::quiet_NaN();
  if (std::optional<Trajectory> truth = source.ground_truth(); truth && live.size() >= 3) {
    eval::TrajectoryEvalOptions eval_options;
    eval_options.max_time_diff_s = 0.25 / options.fps;
    if (auto report = eval::EvaluateTrajectory(*truth, live, eval_options); report.ok()) {
      load->ate_percent = report->ate_sim3_percent_of_path;
    }
  }
}

// Fills the step's figures over its sessions.
void Summarise(const LoadOptions& options, LoadStep* step) {
  std::vector<double> posed_fps;
  std::map<std::string, std::vector<double>> stages;
  step->met = true;
  step->min_posed_fps = std::numeric_limits<double>::infinity();
  for (const SessionLoad& s : step->per_session) {
    if (s.refused) {
      ++step->refused;
      continue;
    }
    posed_fps.push_back(s.posed_fps);
    step->min_posed_fps = std::min(step->min_posed_fps, s.posed_fps);
    step->max_p99_ms = std::max(step->max_p99_ms, s.latency_p99_ms);
    step->total_posed_fps += s.posed_fps;
    if (!std::isnan(s.ate_percent)) step->max_ate_percent = std::max(step->max_ate_percent, s.ate_percent);
    step->met = step->met && s.error.empty() && s.posed_fps >= options.target_posed_fps &&
                s.latency_p99_ms <= options.target_p99_ms;
    for (const auto& [stage, ms] : s.stage_ms) stages[stage].insert(stages[stage].end(), ms.begin(), ms.end());
  }
  if (posed_fps.empty()) {
    step->min_posed_fps = 0.0;
    step->met = false;
  }
  step->median_posed_fps = Median(posed_fps);
  for (auto& [stage, ms] : stages) step->stage_median_ms[stage] = Median(std::move(ms));
}

}  // namespace

absl::Status LoadOptions::Check() const {
  if (!(fps > 0.0 && fps <= 240.0)) return absl::InvalidArgumentError("--fps must lie in (0, 240]");
  if (!(seconds > 0.0 && seconds <= 3600.0)) return absl::InvalidArgumentError("--seconds must lie in (0, 3600]");
  if (!(warmup_s >= 0.0 && warmup_s < seconds)) {
    return absl::InvalidArgumentError("--warmup must lie in [0, --seconds)");
  }
  if (!(ramp_s >= 0.0 && ramp_s <= 600.0)) return absl::InvalidArgumentError("--ramp must lie in [0, 600] s");
  if (frames() - warmup_frames() < 1) return absl::InvalidArgumentError("no frame is measured: raise --seconds");
  if (!(target_posed_fps >= 0.0 && target_posed_fps <= fps)) {
    return absl::InvalidArgumentError("--target-fps must lie in [0, --fps]");
  }
  if (!(target_p99_ms > 0.0 && std::isfinite(target_p99_ms))) {
    return absl::InvalidArgumentError("--target-p99-ms must be positive");
  }
  if (server_pid < 0) return absl::InvalidArgumentError("--server-pid must be positive");
  return connection.Check();
}

absl::StatusOr<LoadStep> RunLoadStep(std::shared_ptr<const EncodedClip> clip, int sessions,
                                     const LoadOptions& options) {
  MARRT_RETURN_IF_ERROR(options.Check());
  if (sessions < 1 || sessions > 256) return absl::InvalidArgumentError("sessions must lie in [1, 256]");
  LoadStep step;
  step.sessions = sessions;
  step.per_session.resize(sessions);
  const auto t0 = std::chrono::steady_clock::now() + std::chrono::milliseconds(50);
  std::vector<std::thread> threads;
  for (int i = 0; i < sessions; ++i) {
    SessionPlan plan;
    plan.frames = options.frames();
    plan.first_measured = options.warmup_frames();
    double offset_s = i / (sessions * options.fps);
    if (options.ramp_s > 0.0) {
      // Arrivals: every session streams until the last one's measured time is over, and only the
      // frames sent while all run past the last one's warm-up are measured.
      offset_s = i * options.ramp_s;
      const double later_s = options.ramp_s * (sessions - 1) - offset_s;
      plan.frames = static_cast<int>(std::lround((options.seconds + later_s) * options.fps));
      plan.first_measured = static_cast<int>(std::lround((options.warmup_s + later_s) * options.fps));
    }
    plan.start_at =
        t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(offset_s));
    threads.emplace_back(RunSession, clip, std::cref(options), plan, &step.per_session[i]);
  }
  // The server's usage over the measured time: from the end of the warm-up to the end of sending.
  std::optional<ProcessUsage> before, after, client_before, client_after;
  // All sessions run past their warm-up from the last one's warm-up to the end.
  const double last_start_s = options.ramp_s * (sessions - 1);
  const auto window_start = t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                     std::chrono::duration<double>(last_start_s + options.warmup_s));
  const auto window_end = t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                   std::chrono::duration<double>(last_start_s + options.seconds));
  std::this_thread::sleep_until(window_start);
  if (auto u = SampleProcess(getpid()); u.ok()) client_before = *u;
  if (options.server_pid > 0) {
    if (auto u = SampleProcess(options.server_pid); u.ok()) before = *u;
  }
  std::this_thread::sleep_until(window_end);
  if (auto u = SampleProcess(getpid()); u.ok()) client_after = *u;
  if (options.server_pid > 0) {
    if (auto u = SampleProcess(options.server_pid); u.ok()) after = *u;
  }
  for (std::thread& t : threads) t.join();
  step.measured_s = options.seconds - options.warmup_s;
  if (client_before && client_after) step.client_cores = (client_after->cpu_s - client_before->cpu_s) / step.measured_s;
  if (before && after) {
    step.server_cores = (after->cpu_s - before->cpu_s) / step.measured_s;
    step.server_rss_mib = after->rss_mib;
  }
  Summarise(options, &step);
  return step;
}

}  // namespace marrt::client
