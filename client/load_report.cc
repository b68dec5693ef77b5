#include "client/load_report.h"

#include <algorithm>
#include <cmath>
#include <set>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "server/core/util/median.h"

namespace marrt::client {
namespace {

double Share(int part, int whole) { return whole > 0 ? 100.0 * part / whole : 0.0; }

// A JSON number; null for NaN and infinities.
std::string Number(double v) { return std::isfinite(v) ? absl::StrFormat("%.6g", v) : "null"; }

std::string Optional(const std::optional<double>& v) { return v ? Number(*v) : "null"; }

// A JSON string of `s` (the ids and errors the server sent).
std::string Quoted(const std::string& s) {
  std::string out = "\"";
  for (unsigned char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += static_cast<char>(c);
    } else if (c < 0x20) {
      out += absl::StrFormat("\\u%04x", c);
    } else {
      out += static_cast<char>(c);
    }
  }
  return out + "\"";
}

struct Totals {
  int measured = 0, posed = 0, superseded = 0, dropped = 0, lost = 0, keyframes = 0, errors = 0;
};

Totals Sum(const LoadStep& step) {
  Totals t;
  for (const SessionLoad& s : step.per_session) {
    t.measured += s.measured;
    t.posed += s.posed;
    t.superseded += s.superseded;
    t.dropped += s.dropped_other;
    t.lost += s.lost;
    t.keyframes += s.keyframes;
    t.errors += s.error.empty() || s.refused ? 0 : 1;
  }
  return t;
}

std::string SessionJson(const SessionLoad& s) {
  std::string stages;
  for (const auto& [stage, ms] : s.stage_ms) {
    absl::StrAppend(&stages, stages.empty() ? "" : ", ", Quoted(stage), ": ", Number(Median(ms)));
  }
  return absl::StrCat(
      "{\"session_id\": ", Quoted(s.session_id), ", \"error\": ", Quoted(s.error),
      ", \"refused\": ", s.refused ? "true" : "false", ", \"sent\": ", s.sent, ", \"answered\": ", s.answered,
      ", \"measured\": ", s.measured, ", \"posed\": ", s.posed, ", \"superseded\": ", s.superseded,
      ", \"dropped_other\": ", s.dropped_other, ", \"lost\": ", s.lost, ", \"not_posed_other\": ", s.not_posed_other,
      ", \"keyframes\": ", s.keyframes, ", \"posed_fps\": ", Number(s.posed_fps),
      ", \"latency_p50_ms\": ", Number(s.latency_p50_ms), ", \"latency_p99_ms\": ", Number(s.latency_p99_ms),
      ", \"ate_percent\": ", Number(s.ate_percent), ", \"stage_median_ms\": {", stages, "}}");
}

}  // namespace

std::optional<int> Capacity(const std::vector<LoadStep>& steps) {
  std::optional<int> best;
  for (const LoadStep& step : steps) {
    if (step.met && (!best || step.admitted() > *best)) best = step.admitted();
  }
  return best;
}

std::string LoadTable(const std::vector<LoadStep>& steps, const LoadOptions& options) {
  std::string out = absl::StrFormat("%8s %21s %7s %7s %7s %6s %7s %7s %6s %7s %6s %7s %6s  %s\n", "sessions",
                                    "posed fps/session", "posed", "supersd", "dropped", "lost", "p50 ms", "p99 ms",
                                    "keyfr", "ATE", "cores", "RSS MiB", "client", "target");
  absl::StrAppend(&out, absl::StrFormat("%8s %21s\n", "", "min / median / total"));
  for (const LoadStep& step : steps) {
    const Totals t = Sum(step);
    std::vector<double> p50;
    for (const SessionLoad& s : step.per_session) {
      if (!s.refused) p50.push_back(s.latency_p50_ms);
    }
    if (p50.empty()) p50.push_back(0.0);
    std::sort(p50.begin(), p50.end());
    absl::StrAppend(
        &out,
        absl::StrFormat("%8d %6.1f / %5.1f / %5.1f %6.1f%% %6.1f%% %6.1f%% %5.1f%% %7.1f %7.1f %5.1f%% %6.2f%% "
                        "%6s %7s %6.2f  %s\n",
                        step.sessions, step.min_posed_fps, step.median_posed_fps, step.total_posed_fps,
                        Share(t.posed, t.measured), Share(t.superseded, t.measured), Share(t.dropped, t.measured),
                        Share(t.lost, t.measured), p50[p50.size() / 2], step.max_p99_ms, Share(t.keyframes, t.measured),
                        step.max_ate_percent, step.server_cores ? absl::StrFormat("%.2f", *step.server_cores) : "-",
                        step.server_rss_mib ? absl::StrFormat("%.0f", *step.server_rss_mib) : "-", step.client_cores,
                        absl::StrCat(step.met ? "met" : (t.errors > 0 ? absl::StrCat(t.errors, " failed") : "missed"),
                                     step.refused > 0 ? absl::StrCat(", ", step.refused, " refused") : "")));
  }
  const std::optional<int> capacity = Capacity(steps);
  absl::StrAppend(
      &out, absl::StrFormat(
                "(over the admitted sessions; p50: the median session's; p99 and ATE: the worst session's; cores: the "
                "server's, client: marrt-load's own; target: every session >= %.1f posed fps "
                "with p99 <= %.0f ms)\n",
                options.target_posed_fps, options.target_p99_ms));
  absl::StrAppend(&out, capacity ? absl::StrCat("capacity: ", *capacity, " sessions at ", options.fps, " fps\n")
                                 : absl::StrCat("capacity: no step met the target\n"));
  return out;
}

std::string StageTable(const std::vector<LoadStep>& steps) {
  std::set<std::string> names;
  for (const LoadStep& step : steps) {
    for (const auto& [stage, ms] : step.stage_median_ms) {
      if (ms > 0.05) names.insert(stage);
    }
  }
  if (names.empty()) return "";
  std::vector<std::string> order(names.begin(), names.end());
  const LoadStep& last = steps.back();
  auto at = [](const LoadStep& step, const std::string& stage) {
    auto it = step.stage_median_ms.find(stage);
    return it == step.stage_median_ms.end() ? 0.0 : it->second;
  };
  std::stable_sort(order.begin(), order.end(),
                   [&](const std::string& a, const std::string& b) { return at(last, a) > at(last, b); });
  std::string out = absl::StrFormat("%-16s", "stage median ms");
  for (const LoadStep& step : steps) absl::StrAppend(&out, absl::StrFormat(" %7s", absl::StrCat("N=", step.sessions)));
  absl::StrAppend(&out, "\n");
  for (const std::string& stage : order) {
    absl::StrAppend(&out, absl::StrFormat("%-16s", stage));
    for (const LoadStep& step : steps) absl::StrAppend(&out, absl::StrFormat(" %7.2f", at(step, stage)));
    absl::StrAppend(&out, "\n");
  }
  return out;
}

std::string LoadJson(const std::vector<LoadStep>& steps, const LoadOptions& options, const LoadRunInfo& info) {
  std::vector<std::string> step_json;
  for (const LoadStep& step : steps) {
    const Totals t = Sum(step);
    std::vector<std::string> sessions, stages;
    for (const SessionLoad& s : step.per_session) sessions.push_back(SessionJson(s));
    for (const auto& [stage, ms] : step.stage_median_ms)
      stages.push_back(absl::StrCat(Quoted(stage), ": ", Number(ms)));
    step_json.push_back(absl::StrCat(
        "{\"sessions\": ", step.sessions, ", \"refused\": ", step.refused, ", \"admitted\": ", step.admitted(),
        ", \"measured_s\": ", Number(step.measured_s), ", \"met\": ", step.met ? "true" : "false",
        ", \"min_posed_fps\": ", Number(step.min_posed_fps), ", \"median_posed_fps\": ", Number(step.median_posed_fps),
        ", \"total_posed_fps\": ", Number(step.total_posed_fps), ", \"max_latency_p99_ms\": ", Number(step.max_p99_ms),
        ", \"max_ate_percent\": ", Number(step.max_ate_percent),
        ", \"posed_share\": ", Number(Share(t.posed, t.measured) / 100.0),
        ", \"superseded_share\": ", Number(Share(t.superseded, t.measured) / 100.0), ", \"dropped_share\": ",
        Number(Share(t.dropped, t.measured) / 100.0), ", \"lost_share\": ", Number(Share(t.lost, t.measured) / 100.0),
        ", \"keyframe_share\": ", Number(Share(t.keyframes, t.measured) / 100.0),
        ", \"server_cores\": ", Optional(step.server_cores), ", \"server_rss_mib\": ", Optional(step.server_rss_mib),
        ", \"client_cores\": ", Number(step.client_cores), ", \"stage_median_ms\": {", absl::StrJoin(stages, ", "),
        "}, \"per_session\": [", absl::StrJoin(sessions, ", "), "]}"));
  }
  const std::optional<int> capacity = Capacity(steps);
  return absl::StrCat("{\"source\": ", Quoted(info.source), ", \"server\": ", Quoted(info.address),
                      ", \"clip_frames\": ", info.clip_frames, ", \"width\": ", info.width,
                      ", \"height\": ", info.height, ", \"mean_frame_kib\": ", Number(info.mean_frame_kib),
                      ", \"fps\": ", Number(options.fps), ", \"seconds\": ", Number(options.seconds),
                      ", \"warmup_s\": ", Number(options.warmup_s), ", \"ramp_s\": ", Number(options.ramp_s),
                      ", \"depth\": ", options.depth ? "true" : "false",
                      ", \"composite\": ", options.composite ? "true" : "false",
                      ", \"target_posed_fps\": ", Number(options.target_posed_fps),
                      ", \"target_p99_ms\": ", Number(options.target_p99_ms),
                      ", \"capacity\": ", capacity ? absl::StrCat(*capacity) : "null", ", \"steps\": [",
                      absl::StrJoin(step_json, ", "), "]}\n");
}

}  // namespace marrt::client
