// marrt-bench tracking: the time complexity of the tracker as a whole (thesis 4.3 / 5.3): the
// per-frame time of the pipeline core from pre-processing to pose (TrackingPipeline::Process),
// with the median of every stage it reports, on a rendered sequence with exact ground truth, and
// in the same process, on the same grey frames, an OpenCV-only visual odometry
// (tools/eval/opencv_vo_baseline.h) with the same feature budget, KLT window and levels. The
// accuracy of both (frames with a pose, ATE after Sim(3) as a percentage of the path) is printed
// next to their speed, so that neither buys speed with accuracy.
//
// The sequence is rendered and converted to grey in memory before anything is timed: rendering
// and decoding are not part of the figures. Each tracker runs `--repeats` times from scratch,
// interleaved (ours, OpenCV, ours, ...); both are deterministic, so every repeat sees the same
// work, and each frame's time is its minimum over the repeats (the least disturbed measurement
// on a shared machine). Percentiles by nearest rank (tools/eval/tracker_run.h): with 120 frames
// the p99 is the second-slowest frame. One thread (cv::setNumThreads(1)).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "server/core/pipeline/pipeline_options.h"
#include "server/core/pipeline/tracking_pipeline.h"
#include "server/core/util/timing.h"
#include "tests/bench/bench_command.h"
#include "tools/eval/opencv_vo_baseline.h"
#include "tools/eval/tracker_adapters.h"
#include "tools/eval/tracker_run.h"
#include "tools/eval/trajectory_metrics.h"
#include "tools/synth/synthetic_sequence.h"

namespace marrt::bench {
namespace {

constexpr char kUsage[] =
    "usage: marrt-bench tracking [--scenario orbit|handheld|forward|rotation|drive|loop] [--frames N]\n"
    "                            [--size WxH] [--seed S] [--noise SIGMA] [--footage] [--shutter F] [--readout F]\n"
    "                            [--exposure-swing F] [--repeats K] [--per-frame]\n"
    "                            [--no-ba] [--no-loop] [--no-pose-prediction] [--global-shutter] [--anchor]\n"
    "                            [--json FILE]\n"
    "\n"
    "Per-frame time of the whole pipeline core, pre-processing to pose (TrackingPipeline::Process\n"
    "with default options), on a rendered sequence with exact ground truth, and on the same grey\n"
    "frames in the same process an OpenCV-only VO baseline: goodFeaturesToTrack +\n"
    "calcOpticalFlowPyrLK (forward-backward), findEssentialMat(RANSAC) + recoverPose +\n"
    "triangulatePoints to initialise, solvePnPRansac against the triangulated points to track, new\n"
    "points by triangulatePoints, re-detection when tracks with a point fall below a fraction; the\n"
    "same feature count, KLT window and levels and thresholds as ours. The frames are rendered and\n"
    "converted to grey in memory first: rendering and decoding are not timed. One thread\n"
    "(cv::setNumThreads(1)).\n"
    "\n"
    "Prints a markdown table (median, p90, p99, max ms per frame, frames with a pose -- live, and\n"
    "those posed only by the revised poses sent once a map initialises --, the first pose, tracked\n"
    "fraction, ATE after Sim(3) alignment as % of the path, orientation error after the best\n"
    "rotation alignment, which is what measures the rotation path), the median of\n"
    "each stage (FrameReport timings) next to the baseline's, local bundle adjustment per keyframe\n"
    "(the \"ba\" stage, n/a while the pipeline has none), the ratio ours/OpenCV and a goal line:\n"
    "ours median <= 8 ms and p99 <= 20 ms per frame.\n"
    "\n"
    "The machines this runs on are shared and noisy: absolute times move with the load of other\n"
    "jobs, so read the ratios (both trackers timed in one process on the same frames, interleaved,\n"
    "each frame's time the minimum over the repeats).\n"
    "\n"
    "  --scenario S    camera path (default orbit; see marrt-synth)\n"
    "  --frames N      frames (default 120; 300 for loop, whose 1.2 turns would move the camera\n"
    "                  0.24 m and 3.6 degrees a frame at 120)\n"
    "  --size WxH      image size (default 640x480)\n"
    "  --seed S        seed of the sequence and of the pipeline (default 1)\n"
    "  --noise SIGMA   additive Gaussian pixel noise of the rendering, grey levels (default 0)\n"
    "  --footage       footage-like degradations (marrt-synth --footage): motion blur, rolling\n"
    "                  shutter, auto-exposure swings, noise 2\n"
    "  --shutter F, --readout F, --exposure-swing F\n"
    "                  each degradation on its own (see marrt-synth --help)\n"
    "  --repeats K     runs of each tracker over the frames (default 3)\n"
    "  --per-frame     also print every frame: state, time, tracked features, pose inliers, note\n"
    "  --no-ba         without local bundle adjustment (on by default in the pipeline)\n"
    "  --no-loop       without loop closure (on by default in the pipeline)\n"
    "  --global-shutter  the tracker is not told the rolling shutter's readout time (the\n"
    "                  footage keeps it): what the correction (camera/rolling_shutter.h) gains\n"
    "  --anchor        tracks aligned against their birth patches after KLT (off by default;\n"
    "                  track/anchored_refiner.h)\n"
    "  --no-pose-prediction  PnP without the motion model's prediction (the previous method: the\n"
    "                  robust scheme on every frame)\n"

    "  --json FILE     also write the results as JSON\n"
    "  --help          this text\n"
    "\n"
    "Rendering takes 110-220 ms a 640x480 frame on the 2-core dev machine (llvmpipe): the default\n"
    "run takes about 40 s, most of it rendering.\n";

constexpr double kGoalMedianMs = 8.0, kGoalP99Ms = 20.0;

int Fail(const std::string& message) {
  std::fprintf(stderr, "marrt-bench tracking: %s\n\n%s", message.c_str(), kUsage);
  return 2;
}

// One tracker's figures on the sequence.
struct TrackerFigures {
  std::string name;
  eval::TrackerRun run;              // the first repeat (poses, states); times replaced below
  std::vector<double> frame_ms;      // per-frame minimum over the repeats
  std::vector<StageTimings> stages;  // per-frame, per-stage minimum over the repeats
  eval::TimeSummary time;
  std::vector<eval::StageSummary> stage_summary;
  eval::TrajectoryReport accuracy;
  int frames_with_pose = 0;
  bool repeats_agree = true;  // every repeat gave the same poses
};

// Per frame, each stage's minimum over the repeats (the stages of the first repeat).
std::vector<StageTimings> StageMinimum(const std::vector<std::vector<StageTimings>>& repeats) {
  std::vector<StageTimings> out;
  if (repeats.empty()) return out;
  for (size_t i = 0; i < repeats.front().size(); ++i) {
    StageTimings frame;
    for (const StageTiming& st : repeats.front()[i].entries()) {
      int64_t best = st.micros;
      for (const auto& r : repeats) {
        if (i >= r.size()) continue;
        for (const StageTiming& other : r[i].entries()) {
          if (other.stage == st.stage) best = std::min(best, other.micros);
        }
      }
      frame.Add(st.stage, best);
    }
    out.push_back(frame);
  }
  return out;
}

bool SamePoses(const eval::TrackerRun& a, const eval::TrackerRun& b) {
  if (a.has_pose != b.has_pose || a.estimate.size() != b.estimate.size()) return false;
  for (size_t i = 0; i < a.estimate.size(); ++i) {
    const Rigid3d& p = a.estimate[i].world_from_cam;
    const Rigid3d& q = b.estimate[i].world_from_cam;
    if ((p.translation - q.translation).norm() > 1e-9 || RotationAngleDeg(p.rotation, q.rotation) > 1e-6) return false;
  }
  return true;
}

std::string Num(double v, int precision) {
  if (!std::isfinite(v)) return "-";
  return absl::StrFormat("%.*f", precision, v);
}

std::string JsonNum(double v) { return std::isfinite(v) ? absl::StrFormat("%.6g", v) : std::string("null"); }

std::string FirstPose(const eval::TrackerRun& run) {
  return run.first_pose_index < 0 ? std::string("never") : absl::StrCat("frame ", run.first_pose_index);
}

std::string MainTable(const TrackerFigures& ours, const TrackerFigures& cv) {
  std::string s =
      "| tracker | frames with pose (live + revised) | first pose | tracked fraction | ATE Sim(3) RMSE m | "
      "ATE % of path | orientation RMSE / max deg | median ms | p90 ms | p99 ms | max ms | mean ms |\n"
      "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  for (const TrackerFigures* f : {&ours, &cv}) {
    const int live = static_cast<int>(f->run.live_estimate.size());
    absl::StrAppend(
        &s, absl::StrFormat("| %s | %d / %d (%d + %d) | %s | %.3f | %s | %s | %s / %s | %s | %s | %s | %s | %s |\n",
                            f->name, f->frames_with_pose, f->run.frames, live, f->frames_with_pose - live,
                            FirstPose(f->run), f->accuracy.tracked_fraction, Num(f->accuracy.ate_sim3.rmse, 4),
                            Num(f->accuracy.ate_sim3_percent_of_path, 2), Num(f->accuracy.ate_rotation_deg.rmse, 3),
                            Num(f->accuracy.ate_rotation_deg.max, 3), Num(f->time.median, 2), Num(f->time.p90, 2),
                            Num(f->time.p99, 2), Num(f->time.max, 2), Num(f->time.mean, 2)));
  }
  absl::StrAppend(&s, absl::StrFormat("| ratio ours / OpenCV | | | | | | | %s | %s | %s | %s | %s |\n",
                                      Num(ours.time.median / cv.time.median, 2), Num(ours.time.p90 / cv.time.p90, 2),
                                      Num(ours.time.p99 / cv.time.p99, 2), Num(ours.time.max / cv.time.max, 2),
                                      Num(ours.time.mean / cv.time.mean, 2)));
  return s;
}

// Our stages next to the baseline's stage doing the same job.
const std::map<std::string, std::string>& CounterpartStage() {
  static const std::map<std::string, std::string> m = {
      {"pyramid", "pyramid"},         {"feam", "klt"},   {"init", "init"}, {"pnp", "pnp"},
      {"triangulate", "triangulate"}, {"feex", "detect"}};
  return m;
}

const eval::StageSummary* FindStage(const std::vector<eval::StageSummary>& stages, const std::string& name) {
  for (const auto& s : stages) {
    if (s.stage == name) return &s;
  }
  return nullptr;
}

std::string StageTable(const TrackerFigures& ours, const TrackerFigures& cv) {
  std::string s =
      "| stage (ours) | frames | median ms | p90 ms | max ms | OpenCV stage | frames | median ms | p90 ms | "
      "max ms | ratio of medians |\n"
      "|---|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|\n";
  std::vector<std::string> used;
  auto row = [&](const eval::StageSummary* a, const std::string& a_name, const eval::StageSummary* b,
                 const std::string& b_name) {
    auto cells = [](const eval::StageSummary* x) {
      return x == nullptr ? std::string("n/a | | |")
                          : absl::StrFormat("%d | %s | %s | %s", x->ms.count, Num(x->ms.median, 3), Num(x->ms.p90, 3),
                                            Num(x->ms.max, 3));
    };
    const std::string ratio = a != nullptr && b != nullptr ? Num(a->ms.median / b->ms.median, 2) : std::string("-");
    absl::StrAppend(&s, absl::StrFormat("| %s | %s | %s | %s | %s |\n", a_name.empty() ? "-" : a_name, cells(a),
                                        b_name.empty() ? "-" : b_name, cells(b), ratio));
  };
  for (const eval::StageSummary& st : ours.stage_summary) {
    const auto it = CounterpartStage().find(st.stage);
    const std::string other = it == CounterpartStage().end() ? "" : it->second;
    row(&st, st.stage, other.empty() ? nullptr : FindStage(cv.stage_summary, other), other);
    if (!other.empty()) used.push_back(other);
  }
  if (FindStage(ours.stage_summary, "ba") == nullptr) row(nullptr, "ba", nullptr, "");
  for (const eval::StageSummary& st : cv.stage_summary) {
    if (std::find(used.begin(), used.end(), st.stage) == used.end()) row(nullptr, "", &st, st.stage);
  }
  return s;
}

std::string BaLine(const TrackerFigures& ours) {
  const eval::StageSummary* ba = FindStage(ours.stage_summary, "ba");
  if (ba == nullptr) {
    return "Local bundle adjustment per keyframe: none ran (--no-ba, or no map with two keyframes to adjust)\n";
  }
  return absl::StrFormat(
      "Local bundle adjustment per keyframe: median %.2f ms, p90 %.2f ms, max %.2f ms over %d keyframes\n",
      ba->ms.median, ba->ms.p90, ba->ms.max, ba->ms.count);
}

bool GoalMet(const TrackerFigures& ours) { return ours.time.median <= kGoalMedianMs && ours.time.p99 <= kGoalP99Ms; }

std::string GoalLine(const TrackerFigures& ours) {
  const bool median_ok = ours.time.median <= kGoalMedianMs, p99_ok = ours.time.p99 <= kGoalP99Ms;
  return absl::StrFormat(
      "Goal (ours, per frame: median <= %.0f ms and p99 <= %.0f ms): %s: median %.2f ms (%s), p99 %.2f ms (%s)\n",
      kGoalMedianMs, kGoalP99Ms, GoalMet(ours) ? "MET" : "NOT MET", ours.time.median, median_ok ? "met" : "too slow",
      ours.time.p99, p99_ok ? "met" : "too slow");
}

std::string PerFrameTable(const TrackerFigures& ours, const TrackerFigures& cv) {
  std::string s =
      "| frame | ours state | ms | tracked | inliers | note | OpenCV state | ms | tracked | inliers | note |\n"
      "|---:|---|---:|---:|---:|---|---|---:|---:|---:|---|\n";
  for (int i = 0; i < ours.run.frames && i < cv.run.frames; ++i) {
    absl::StrAppend(
        &s, absl::StrFormat("| %d | %s | %.2f | %d | %d | %s | %s | %.2f | %d | %d | %s |\n", i, ours.run.states[i],
                            ours.frame_ms[i], ours.run.tracked[i], ours.run.inliers[i], ours.run.notes[i],
                            cv.run.states[i], cv.frame_ms[i], cv.run.tracked[i], cv.run.inliers[i], cv.run.notes[i]));
  }
  return s;
}

std::string TrackerJson(const TrackerFigures& f) {
  std::string stages;
  for (size_t i = 0; i < f.stage_summary.size(); ++i) {
    const auto& st = f.stage_summary[i];
    absl::StrAppend(&stages, absl::StrFormat("{\"stage\": \"%s\", \"frames\": %d, \"median_ms\": %s, \"p90_ms\": %s, "
                                             "\"max_ms\": %s}%s",
                                             st.stage, st.ms.count, JsonNum(st.ms.median), JsonNum(st.ms.p90),
                                             JsonNum(st.ms.max), i + 1 < f.stage_summary.size() ? ", " : ""));
  }
  return absl::StrFormat(
      "{\"name\": \"%s\", \"frames\": %d, \"frames_with_pose\": %d, \"frames_with_live_pose\": %d, "
      "\"first_pose_index\": %d, "
      "\"repeats_agree\": %s, \"median_ms\": %s, \"p90_ms\": %s, \"p99_ms\": %s, \"max_ms\": %s, \"mean_ms\": %s, "
      "\"stages\": [%s], \"accuracy\": %s}",
      f.name, f.run.frames, f.frames_with_pose, static_cast<int>(f.run.live_estimate.size()), f.run.first_pose_index,
      f.repeats_agree ? "true" : "false", JsonNum(f.time.median), JsonNum(f.time.p90), JsonNum(f.time.p99),
      JsonNum(f.time.max), JsonNum(f.time.mean), stages, eval::ToJson(f.accuracy));
}

constexpr int kLoopFrames = 300;  // the loop's default frame count (the walk loop_test renders)

int RunTrackingBench(int argc, char** argv) {
  synth::SynthOptions so;
  int repeats = 3;
  bool per_frame = false, bundle_adjustment = true, pose_prediction = true, loop_closure = true, shutter_model = true,
       anchor = false;
  bool frames_given = false;
  std::string json_path;
  for (int i = 1; i < argc; ++i) {
    std::string flag = argv[i], value;
    const size_t eq = flag.find('=');
    const bool inline_value = eq != std::string::npos;
    if (inline_value) {
      value = flag.substr(eq + 1);
      flag = flag.substr(0, eq);
    }
    if (flag == "--help" || flag == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    }
    if (flag == "--per-frame" && !inline_value) {
      per_frame = true;
      continue;
    }
    if (flag == "--no-ba" && !inline_value) {
      bundle_adjustment = false;
      continue;
    }
    if (flag == "--no-loop" && !inline_value) {
      loop_closure = false;
      continue;
    }
    if (flag == "--anchor" && !inline_value) {
      anchor = true;
      continue;
    }
    if (flag == "--global-shutter" && !inline_value) {
      shutter_model = false;
      continue;
    }
    if (flag == "--no-pose-prediction" && !inline_value) {
      pose_prediction = false;
      continue;
    }
    if (flag == "--footage" && !inline_value) {
      synth::ApplyFootageDegradations(&so);  // later flags (--noise) still apply over it
      continue;
    }

    if (!inline_value) {
      if (i + 1 >= argc) return Fail(absl::StrCat(flag, ": expected a value"));
      value = argv[++i];
    }
    if (flag == "--scenario") {
      so.scenario = value;
    } else if (flag == "--frames") {
      if (!absl::SimpleAtoi(value, &so.frames))
        return Fail(absl::StrCat("--frames: expected an integer, got '", value, "'"));
      frames_given = true;
    } else if (flag == "--size") {
      const std::vector<std::string> wh = absl::StrSplit(value, 'x');
      if (wh.size() != 2 || !absl::SimpleAtoi(wh[0], &so.width) || !absl::SimpleAtoi(wh[1], &so.height)) {
        return Fail(absl::StrCat("--size: expected WxH, e.g. 640x480, got '", value, "'"));
      }
    } else if (flag == "--seed") {
      if (!absl::SimpleAtoi(value, &so.seed))
        return Fail(absl::StrCat("--seed: expected an unsigned integer, got '", value, "'"));
    } else if (flag == "--noise") {
      if (!absl::SimpleAtod(value, &so.noise_sigma))
        return Fail(absl::StrCat("--noise: expected a number, got '", value, "'"));
    } else if (flag == "--shutter" || flag == "--readout" || flag == "--exposure-swing") {
      double* field = flag == "--shutter"   ? &so.shutter.exposure
                      : flag == "--readout" ? &so.shutter.readout
                                            : &so.exposure_swing;
      if (!absl::SimpleAtod(value, field)) return Fail(absl::StrCat(flag, ": expected a number, got '", value, "'"));
    } else if (flag == "--repeats") {
      if (!absl::SimpleAtoi(value, &repeats) || repeats < 1) {
        return Fail(absl::StrCat("--repeats: expected an integer >= 1, got '", value, "'"));
      }
    } else if (flag == "--json") {
      json_path = value;
    } else {
      return Fail(absl::StrCat("unknown flag '", flag, "'"));
    }
  }
  // The loop spans its path over the frame count: at the common default it is a run, not a walk.
  if (!frames_given && so.scenario == "loop") so.frames = kLoopFrames;
  if (absl::Status s = so.Check(); !s.ok()) return Fail(std::string(s.message()));
  cv::setNumThreads(1);

  // Render everything first: nothing below the timers decodes or renders.
  const Stopwatch render_watch;
  auto seq = synth::SyntheticSequence::Create(so);
  if (!seq.ok()) {
    std::fprintf(stderr, "marrt-bench tracking: cannot create the sequence: %s\n",
                 std::string(seq.status().message()).c_str());
    return 1;
  }
  std::vector<cv::Mat> frames;
  std::vector<double> stamps;
  for (int i = 0; i < (*seq)->num_frames(); ++i) {
    auto frame = (*seq)->Render(i);
    if (!frame.ok()) {
      std::fprintf(stderr, "marrt-bench tracking: frame %d: %s\n", i, std::string(frame.status().message()).c_str());
      return 1;
    }
    cv::Mat gray;
    cv::cvtColor(frame->image, gray, cv::COLOR_BGR2GRAY);
    frames.push_back(gray);
    stamps.push_back(frame->timestamp_s);
  }
  const Trajectory ground_truth = (*seq)->GroundTruth();
  const double render_s = render_watch.ElapsedSeconds();
  std::fprintf(stderr, "rendered %zu frames in %.1f s (%s; not timed)\n", frames.size(), render_s,
               (*seq)->renderer_name().c_str());

  CameraIntrinsics camera = (*seq)->intrinsics();
  if (!shutter_model) camera.readout_s = 0.0;
  PipelineOptions pipeline_options;
  pipeline_options.seed = so.seed;
  pipeline_options.bundle_adjustment.enabled = bundle_adjustment;
  pipeline_options.loop_closer.enabled = loop_closure;
  pipeline_options.anchor.enabled = anchor;
  pipeline_options.pnp.use_prediction = pose_prediction;
  const eval::OpenCvVoOptions baseline_options = eval::BaselineOptionsLike(pipeline_options);
  const eval::FrameFunction frame_fn = [&](int i) -> absl::StatusOr<cv::Mat> { return frames[i]; };
  const std::function<double(int)> stamp_fn = [&](int i) { return stamps[i]; };
  const int n = static_cast<int>(frames.size());

  TrackerFigures ours, cv_vo;
  ours.name = "ours (TrackingPipeline)";
  cv_vo.name = "OpenCV VO baseline";
  std::vector<std::vector<double>> ours_ms, cv_ms;
  std::vector<std::vector<StageTimings>> ours_stages, cv_stages;
  for (int r = 0; r < repeats; ++r) {
    auto pipeline = TrackingPipeline::Create(camera, pipeline_options);
    auto baseline = eval::OpenCvVoBaseline::Create(camera, baseline_options);
    if (!pipeline.ok() || !baseline.ok()) {
      std::fprintf(stderr, "marrt-bench tracking: %s\n",
                   std::string((!pipeline.ok() ? pipeline.status() : baseline.status()).message()).c_str());
      return 1;
    }
    for (TrackerFigures* f : {&ours, &cv_vo}) {
      const bool is_ours = f == &ours;
      auto run = eval::RunTracker(is_ours ? eval::TrackWith(pipeline->get()) : eval::TrackWith(baseline->get()),
                                  frame_fn, stamp_fn, n);
      if (!run.ok()) {
        std::fprintf(stderr, "marrt-bench tracking: %s\n", std::string(run.status().message()).c_str());
        return 1;
      }
      if (r == 0) {
        f->run = *run;
      } else {
        f->repeats_agree = f->repeats_agree && SamePoses(f->run, *run);
      }
      (is_ours ? ours_ms : cv_ms).push_back(run->frame_ms);
      (is_ours ? ours_stages : cv_stages).push_back(run->stage_timings);
    }
    std::fprintf(stderr, "repeat %d of %d done\n", r + 1, repeats);
  }
  for (TrackerFigures* f : {&ours, &cv_vo}) {
    const bool is_ours = f == &ours;
    f->frame_ms = eval::PerFrameMinimum(is_ours ? ours_ms : cv_ms);
    f->stages = StageMinimum(is_ours ? ours_stages : cv_stages);
    f->time = eval::Summarize(f->frame_ms);
    f->stage_summary = eval::SummarizeStages(f->stages);
    f->frames_with_pose = static_cast<int>(f->run.estimate.size());
    auto accuracy = eval::EvaluateTrajectory(ground_truth, f->run.estimate);
    if (!accuracy.ok()) {
      std::fprintf(stderr, "marrt-bench tracking: %s\n", std::string(accuracy.status().message()).c_str());
      return 1;
    }
    f->accuracy = *accuracy;
  }

  std::printf(
      "marrt-bench tracking: %s, %d frames %dx%d, seed %llu, noise %.1f, shutter %.2f / readout %.2f, exposure swing "
      "%.2f; per-frame time of Process() only "
      "(frames rendered to grey in memory first), minimum over %d interleaved repeats; one thread; "
      "ATE after Sim(3) alignment to the exact ground truth (path %.2f m)%s\n\n",
      so.scenario.c_str(), n, so.width, so.height, static_cast<unsigned long long>(so.seed), so.noise_sigma,
      so.shutter.exposure, so.shutter.readout, so.exposure_swing, repeats, ours.accuracy.path_length,
      ours.repeats_agree && cv_vo.repeats_agree ? "" : "; WARNING: repeats gave different poses");
  std::fputs(MainTable(ours, cv_vo).c_str(), stdout);
  std::printf("\nStages (median over the frames each ran on; ours from FrameReport timings):\n\n");
  std::fputs(StageTable(ours, cv_vo).c_str(), stdout);
  std::printf("\n%s", BaLine(ours).c_str());
  std::printf("%s", GoalLine(ours).c_str());
  if (per_frame)
    std::printf("\nPer frame (times: minimum over the repeats):\n\n%s", PerFrameTable(ours, cv_vo).c_str());

  if (!json_path.empty()) {
    std::FILE* f = std::fopen(json_path.c_str(), "w");
    if (f == nullptr) return Fail(absl::StrCat("--json: cannot write '", json_path, "'"));
    const eval::StageSummary* ba = FindStage(ours.stage_summary, "ba");
    std::fprintf(f,
                 "{\n  \"scenario\": \"%s\", \"frames\": %d, \"width\": %d, \"height\": %d, \"seed\": %llu, "
                 "\"noise\": %g, \"repeats\": %d,\n  \"ours\": %s,\n  \"opencv\": %s,\n"
                 "  \"ratio_median\": %s, \"ratio_p99\": %s, \"ba_median_ms\": %s,\n"
                 "  \"goal\": {\"median_ms\": %g, \"p99_ms\": %g, \"met\": %s}\n}\n",
                 so.scenario.c_str(), n, so.width, so.height, static_cast<unsigned long long>(so.seed), so.noise_sigma,
                 repeats, TrackerJson(ours).c_str(), TrackerJson(cv_vo).c_str(),
                 JsonNum(ours.time.median / cv_vo.time.median).c_str(), JsonNum(ours.time.p99 / cv_vo.time.p99).c_str(),
                 ba == nullptr ? "null" : JsonNum(ba->ms.median).c_str(), kGoalMedianMs, kGoalP99Ms,
                 GoalMet(ours) ? "true" : "false");
    std::fclose(f);
  }
  return 0;
}

}  // namespace

MARRT_BENCH_COMMAND(tracking, "per-frame time + accuracy of the whole tracker vs an OpenCV-only VO baseline",
                    RunTrackingBench);

}  // namespace marrt::bench
