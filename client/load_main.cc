// marrt-load: the service benchmark (issue 17). Opens N sessions at once against a running
// marrt-server, each on its own connection, each sending a clip encoded once (a rendered scene
// with ground truth by default) paced at a camera's rate, for every N of --sessions in turn; then
// prints per step the posed frames a second each session got, where the other frames went
// (superseded, dropped, lost), the latency of the posed frames, the share of keyframes, the
// accuracy against the ground truth, and the server's cores and memory (--server-pid), with the
// largest N that met the target. --json writes the same figures for machines.
//   marrt-load --server 127.0.0.1:50051 --sessions 1,2,4,8 --seconds 20 --server-pid $(pidof marrt-server)
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "client/connection.h"
#include "client/encoded_clip.h"
#include "client/frame_source.h"
#include "client/load_report.h"
#include "client/load_run.h"
#include "server/core/util/dashed_flags.h"
#include "server/core/util/version.h"

ABSL_FLAG(std::string, server, "127.0.0.1:50051", "marrt-server address HOST:PORT");
ABSL_FLAG(std::string, tls_ca, "", "PEM CA that signed the server's certificate: connect with TLS");
ABSL_FLAG(std::string, tls_server_name, "", "the name the server's certificate carries (default: the host)");
ABSL_FLAG(std::string, token_file, "", "file whose first line is the bearer token sent with every stream");
ABSL_FLAG(std::string, sessions, "1,2,4,8",
          "the steps: sessions at once, comma-separated, ranges allowed (1-12); each step opens fresh sessions");
ABSL_FLAG(double, fps, 30.0, "each session's camera rate, frames a second");
ABSL_FLAG(double, seconds, 20.0, "how long each session streams in a step");
ABSL_FLAG(double, warmup, 4.0, "the first seconds of each session are not measured (opening, initialisation)");
ABSL_FLAG(double, ramp, 0.0,
          "seconds between the sessions' starts within a step (arrivals one after another, as admission control "
          "sees them); 0: all at once");
ABSL_FLAG(double, pause, 2.0, "seconds between steps (the server closes the last step's sessions)");
ABSL_FLAG(std::string, source, "synthetic:orbit",
          "what the clip is made of: synthetic:SCENARIO (rendered, with ground truth), a folder or a video file");
ABSL_FLAG(int, clip_frames, 120, "frames in the clip (played forth and back)");
ABSL_FLAG(std::string, size, "640x480", "image size of a synthetic clip, WxH");
ABSL_FLAG(double, hfov, 60.0, "horizontal field of view, degrees, for a clip whose source knows no camera");
ABSL_FLAG(int, jpeg_quality, 90, "JPEG quality of the clip, 1..100");
ABSL_FLAG(bool, depth, false, "ask every session for depth maps");
ABSL_FLAG(bool, composite, false, "ask every session for composited frames (a cube on a tapped anchor)");
ABSL_FLAG(int, server_pid, 0, "the server's process id on this machine: report its CPU and memory from /proc");
ABSL_FLAG(double, target_fps, -1.0,
          "a step meets the target when every session gets this many posed frames a second (default: 0.9 x --fps, "
          "27 at 30)");
ABSL_FLAG(double, target_p99_ms, 50.0, "... with its posed frames' 99th-percentile latency at most this");
ABSL_FLAG(std::string, json, "", "also write the figures as JSON to this file");

namespace {

int Fail(const absl::Status& status) {
  std::fprintf(stderr, "marrt-load: %s\n", std::string(status.message()).c_str());
  return status.code() == absl::StatusCode::kInvalidArgument ? 2 : 1;
}

// "1,2,4-6" -> 1 2 4 5 6; each in [1, 256], at most 64 steps.
absl::StatusOr<std::vector<int>> ParseSteps(const std::string& text) {
  std::vector<int> steps;
  for (absl::string_view part : absl::StrSplit(text, ',', absl::SkipWhitespace())) {
    const std::vector<absl::string_view> range = absl::StrSplit(part, absl::MaxSplits('-', 1));
    int first = 0, last = 0;
    if (!absl::SimpleAtoi(range[0], &first) || !absl::SimpleAtoi(range.size() == 2 ? range[1] : range[0], &last) ||
        first < 1 || last < first || last > 256) {
      return absl::InvalidArgumentError(
          absl::StrCat("--sessions: '", part, "' is not a count or a range A-B within [1, 256]"));
    }
    for (int n = first; n <= last; ++n) steps.push_back(n);
    if (steps.size() > 64) return absl::InvalidArgumentError("--sessions: at most 64 steps");
  }
  if (steps.empty()) return absl::InvalidArgumentError("--sessions is empty");
  return steps;
}

absl::StatusOr<marrt::client::LoadOptions> OptionsFromFlags() {
  marrt::client::LoadOptions options;
  options.fps = absl::GetFlag(FLAGS_fps);
  options.seconds = absl::GetFlag(FLAGS_seconds);
  options.warmup_s = absl::GetFlag(FLAGS_warmup);
  options.ramp_s = absl::GetFlag(FLAGS_ramp);
  options.depth = absl::GetFlag(FLAGS_depth);
  options.composite = absl::GetFlag(FLAGS_composite);
  options.server_pid = absl::GetFlag(FLAGS_server_pid);
  options.target_posed_fps =
      absl::GetFlag(FLAGS_target_fps) < 0.0 ? 0.9 * options.fps : absl::GetFlag(FLAGS_target_fps);
  options.target_p99_ms = absl::GetFlag(FLAGS_target_p99_ms);
  options.connection.address = absl::GetFlag(FLAGS_server);
  options.connection.tls_ca_file = absl::GetFlag(FLAGS_tls_ca);
  options.connection.tls_server_name = absl::GetFlag(FLAGS_tls_server_name);
  options.connection.token_file = absl::GetFlag(FLAGS_token_file);
  if (absl::Status st = options.Check(); !st.ok()) return st;
  return options;
}

// The clip's settings from the flags, checked before anything is rendered or connected.
struct ClipSettings {
  marrt::client::SourceOptions source;
  marrt::client::FrameEncoderOptions encoder;
  double hfov_deg = 60.0;
};

absl::StatusOr<ClipSettings> ClipSettingsFromFlags() {
  ClipSettings settings;
  marrt::client::SourceOptions& source_options = settings.source;
  source_options.frames = absl::GetFlag(FLAGS_clip_frames);
  source_options.fps = absl::GetFlag(FLAGS_fps);
  if (std::sscanf(absl::GetFlag(FLAGS_size).c_str(), "%dx%d", &source_options.width, &source_options.height) != 2 ||
      source_options.width < 16 || source_options.height < 16 || source_options.width > 4096 ||
      source_options.height > 4096) {
    return absl::InvalidArgumentError("--size must be WxH within [16, 4096], e.g. 640x480");
  }
  settings.encoder.jpeg_quality = absl::GetFlag(FLAGS_jpeg_quality);
  if (settings.encoder.jpeg_quality < 1 || settings.encoder.jpeg_quality > 100) {
    return absl::InvalidArgumentError("--jpeg-quality must lie in [1, 100]");
  }
  settings.hfov_deg = absl::GetFlag(FLAGS_hfov);
  if (!(settings.hfov_deg > 1.0 && settings.hfov_deg < 179.0)) {
    return absl::InvalidArgumentError("--hfov must lie in (1, 179) degrees");
  }
  if (source_options.frames < 2 || source_options.frames > 10000) {
    return absl::InvalidArgumentError("--clip-frames must lie in [2, 10000]");
  }
  return settings;
}

// The clip: the source's frames encoded once; a source without a camera gets one from --hfov.
absl::StatusOr<std::shared_ptr<const marrt::client::EncodedClip>> MakeClip(const ClipSettings& settings,
                                                                           marrt::client::LoadRunInfo* info) {
  const marrt::client::SourceOptions& source_options = settings.source;
  const double hfov = settings.hfov_deg;
  auto source = marrt::client::OpenFrameSource(absl::GetFlag(FLAGS_source), source_options);
  if (!source.ok()) return source.status();
  std::optional<marrt::CameraIntrinsics> camera;
  if (!(*source)->intrinsics()) {
    // A folder or a video: peek at the first frame for the size, then start again.
    auto peek = (*source)->Next();
    if (!peek.ok()) return peek.status();
    if (!peek->has_value()) return absl::InvalidArgumentError("--source yields no frames");
    marrt::CameraIntrinsics c;
    c.width = (*peek)->image.cols;
    c.height = (*peek)->image.rows;
    c.fx = c.fy = 0.5 * c.width / std::tan(0.5 * hfov * M_PI / 180.0);
    c.cx = 0.5 * (c.width - 1);
    c.cy = 0.5 * (c.height - 1);
    camera = c;
    source = marrt::client::OpenFrameSource(absl::GetFlag(FLAGS_source), source_options);
    if (!source.ok()) return source.status();
  }
  auto clip = marrt::client::EncodedClip::Encode(source->get(), source_options.frames, settings.encoder, camera);
  if (!clip.ok()) return clip.status();
  info->source = (*source)->description();
  info->clip_frames = (*clip)->size();
  info->width = (*clip)->camera().width;
  info->height = (*clip)->camera().height;
  info->mean_frame_kib = (*clip)->mean_bytes() / 1024.0;
  return clip;
}

}  // namespace

int main(int argc, char** argv) {
  if (marrt::PrintVersionIfAsked(argc, argv, "marrt-load")) return 0;
  marrt::DashedFlags flags(argc, argv);
  absl::SetProgramUsageMessage(
      "marrt-load [--server HOST:PORT] [--sessions 1,2,4,8] [--fps 30] [--seconds 20] [--server-pid PID] "
      "[--json FILE]: N concurrent sessions against a running marrt-server, per step");
  const std::vector<char*> rest = absl::ParseCommandLine(flags.argc(), flags.argv());
  if (rest.size() > 1) return Fail(absl::InvalidArgumentError(absl::StrCat("unexpected argument '", rest[1], "'")));
  auto steps = ParseSteps(absl::GetFlag(FLAGS_sessions));
  if (!steps.ok()) return Fail(steps.status());
  auto options = OptionsFromFlags();
  if (!options.ok()) return Fail(options.status());
  const double pause = absl::GetFlag(FLAGS_pause);
  if (!(pause >= 0.0 && pause <= 600.0)) return Fail(absl::InvalidArgumentError("--pause must lie in [0, 600]"));

  auto clip_settings = ClipSettingsFromFlags();
  if (!clip_settings.ok()) return Fail(clip_settings.status());
  if (auto channel = marrt::client::Connect(options->connection); !channel.ok()) return Fail(channel.status());
  marrt::client::LoadRunInfo info;
  info.address = options->connection.address;
  auto clip = MakeClip(*clip_settings, &info);
  if (!clip.ok()) return Fail(clip.status());
  std::fprintf(stderr, "marrt-load: %s, %dx%d, %.1f KiB a frame, -> %s at %.0f fps for %.0f s a step\n",
               info.source.c_str(), info.width, info.height, info.mean_frame_kib, info.address.c_str(), options->fps,
               options->seconds);

  std::vector<marrt::client::LoadStep> results;
  for (size_t i = 0; i < steps->size(); ++i) {
    const int n = (*steps)[i];
    if (i > 0) std::this_thread::sleep_for(std::chrono::duration<double>(pause));
    std::fprintf(stderr, "marrt-load: step %zu/%zu: %d session%s ...\n", i + 1, steps->size(), n, n == 1 ? "" : "s");
    auto step = marrt::client::RunLoadStep(*clip, n, *options);
    if (!step.ok()) return Fail(step.status());
    for (const marrt::client::SessionLoad& s : step->per_session) {
      if (!s.error.empty()) {
        std::fprintf(stderr, "marrt-load:   a session %s: %s\n", s.refused ? "was refused" : "failed", s.error.c_str());
      }
    }
    std::fprintf(stderr, "marrt-load:   %.1f posed fps per session at worst, p99 %.1f ms at worst: %s\n",
                 step->min_posed_fps, step->max_p99_ms, step->met ? "met" : "missed");
    results.push_back(*std::move(step));
  }
  std::printf("%s\n%s", marrt::client::LoadTable(results, *options).c_str(),
              marrt::client::StageTable(results).c_str());
  if (const std::string path = absl::GetFlag(FLAGS_json); !path.empty()) {
    std::ofstream out(path);
    out << marrt::client::LoadJson(results, *options, info);
    if (!out) return Fail(absl::InternalError(absl::StrCat("cannot write --json ", path)));
    std::fprintf(stderr, "marrt-load: wrote %s\n", path.c_str());
  }
  return 0;
}
