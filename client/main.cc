// marrt-client: the thin client. Captures frames (image folder, video file, the built-in
// synthetic scene, or a GStreamer source URI: camera, RTSP, file, HTTP, test pattern, pipeline),
// streams them to marrt-server over Track, prints progress, and saves what comes back (see
// client/run_recorder.h for the files).
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/highgui.hpp>
#include <opencv2/imgcodecs.hpp>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "absl/flags/usage_config.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "client/calibrate_client.h"
#include "client/connection.h"
#include "client/frame_source.h"
#include "client/ingest_client.h"
#include "client/progress_line.h"
#include "client/run_recorder.h"
#include "client/track_client.h"
#include "client/video_writer.h"
#include "server/core/camera/calibration_io.h"
#include "server/core/util/dashed_flags.h"
#include "server/core/util/timing.h"
#include "server/core/util/version.h"

ABSL_FLAG(std::string, server, "127.0.0.1:50051", "marrt-server address HOST:PORT");
ABSL_FLAG(
    std::string, source, "synthetic:orbit",
    "a folder of images (sorted by name), a video file, synthetic:orbit|handheld|forward|rotation|drive|loop, or a "
    "GStreamer source URI captured here: v4l2:///dev/videoN, rtsp://..., file:///..., http(s)://..., "
    "testsrc:[width=..,height=..,fps=..,pattern=..,num-buffers=..,live=..], gst:PIPELINE");
ABSL_FLAG(double, capture_timeout, 10.0,
          "GStreamer --source: seconds to wait for a frame (the first included) before giving up");
ABSL_FLAG(std::string, calibration, "", "OpenCV YAML with camera_matrix and distortion_coefficients");
ABSL_FLAG(std::string, intrinsics, "", "fx,fy,cx,cy (no distortion), instead of --calibration");
ABSL_FLAG(double, readout_s, -1.0,
          "rolling shutter: seconds the camera takes to read a frame's rows, top to bottom (0: a global "
          "shutter; phones 0.01-0.03); default: the calibration file's rolling_shutter_readout_s, else 0");
ABSL_FLAG(double, fps, 30.0, "pacing, and timestamps index/fps for sources without times");
ABSL_FLAG(bool, max_rate, false, "send each frame as soon as the previous one is answered");
ABSL_FLAG(std::string, out, "", "folder for poses.tum, frames.jsonl, summary.json (empty: save nothing)");
ABSL_FLAG(std::string, encoding, "jpeg", "how frames travel: jpeg, png, gray (raw GRAY8) or bgr (raw BGR8)");
ABSL_FLAG(int, jpeg_quality, 95, "JPEG quality 1..100");
ABSL_FLAG(int, frames, 120, "frames of a synthetic source");
ABSL_FLAG(std::string, size, "640x480", "image size of a synthetic source, WxH");
ABSL_FLAG(uint64_t, seed, 1, "seed of a synthetic source");
ABSL_FLAG(double, noise, 0.0, "pixel noise sigma of a synthetic source (grey levels)");
ABSL_FLAG(int, max_frames, 0, "stop after this many frames (0: all)");
ABSL_FLAG(std::string, session, "",
          "session id to create or join, sent as x-marrt-session for balancers (empty: a fresh random id)");
ABSL_FLAG(int, reconnect, 5,
          "when the server drains or the stream is cut (UNAVAILABLE): attempts in a row to connect again and open "
          "the session anew, backing off from 0.25 s to 4 s (0: give up at once)");
ABSL_FLAG(std::string, camera_id, "cam0", "this camera's id in the session");
ABSL_FLAG(bool, features, false, "ask for the tracked 2-D features in every response");
ABSL_FLAG(bool, undistort_frames, false,
          "ask the server to undistort whole frames before tracking (RaR; needs a calibration with distortion)");
ABSL_FLAG(bool, quiet, false, "no progress line");
ABSL_FLAG(double, connect_timeout, 10.0, "seconds to wait for the server");
ABSL_FLAG(std::string, tls_ca, "", "PEM CA that signed the server's certificate: connect with TLS");
ABSL_FLAG(std::string, tls_cert, "", "PEM client certificate for mutual TLS (with --tls-key)");
ABSL_FLAG(std::string, tls_key, "", "PEM private key of --tls-cert");
ABSL_FLAG(std::string, tls_server_name, "",
          "the name the server's certificate must carry (default: the --server host)");
ABSL_FLAG(std::string, token_file, "",
          "file whose first line is the bearer token the server asks for (never on the command line)");
ABSL_FLAG(int, max_receive_mb, 64, "largest response accepted, MiB");
ABSL_FLAG(std::string, open, "",
          "a SessionOpen as protobuf JSON, merged over what the flags set (any pipeline option, e.g. "
          "{\"options\": {\"tracker\": {\"max_features\": 800}}})");
ABSL_FLAG(double, keepalive_s, 30.0, "HTTP/2 keepalive ping interval, seconds (0: off; at least 10)");
ABSL_FLAG(std::string, board, "9x6", "calibrate: board size — inner corners (chessboard) or squares (ChArUco), CxR");
ABSL_FLAG(std::string, board_type, "chessboard", "calibrate: chessboard or charuco");
ABSL_FLAG(double, square, 0.025, "calibrate: square side, metres");
ABSL_FLAG(double, marker, 0.0, "calibrate: ChArUco marker side, metres");
ABSL_FLAG(std::string, dictionary, "DICT_4X4_50", "calibrate: ChArUco dictionary");
ABSL_FLAG(std::string, store_as, "", "calibrate: also keep the result on the server under this name");
ABSL_FLAG(std::string, ingest, "",
          "instead of sending frames, ask the server to open this source itself: v4l2:///dev/videoN, rtsp://..., "
          "file:///..., gst:PIPELINE, testsrc:[width=..,height=..] (needs --calibration, or --intrinsics with --size)");
ABSL_FLAG(double, scale_height, 0.0,
          "metric scale (SCal): the camera's height over the ground in view, metres (0: none)");
ABSL_FLAG(std::string, scale_chessboard, "",
          "metric scale (SCal): a chessboard in view, CxR:SQUARE_M inner corners and square side, e.g. 8x6:0.03");
ABSL_FLAG(bool, depth, false, "ask for depth maps (saved under --out as depth/NNNNNN.png, 16-bit)");
ABSL_FLAG(bool, composite, false,
          "ask for composited frames, the virtual models drawn in (saved under --out as composite/NNNNNN.jpg)");
ABSL_FLAG(int, composite_quality, 0, "JPEG quality of composited frames 1..100 (0: the server's)");
ABSL_FLAG(int, map_every, 0,
          "ask for the map's changes every N frames (outputs.map) and save it under --out as map.ply (points: "
          "colour, observations) and map_keyframes.tum; 0: no map");
ABSL_FLAG(std::string, model, "",
          "virtual models, comma-separated: cube, axes, grid or a .obj / .ply file; they hang on the anchor placed "
          "by --tap");
ABSL_FLAG(double, model_scale, 0.3,
          "size of the models: a fraction of the tap distance while the map is not metric, metres once it is");
ABSL_FLAG(std::string, tap, "",
          "U,V: place the models' anchor where the ray through this pixel meets the scene, once tracking has a "
          "pose (default with --model: the image centre)");
ABSL_FLAG(std::string, composite_video, "",
          "also write the composited frames to a video through GStreamer: .mp4 (H.264) or .avi (MJPEG as sent)");
ABSL_FLAG(bool, show, false,
          "show the composited frames in a window as they arrive (needs a display; implies --composite)");
ABSL_FLAG(bool, check_health, false, "only ask the server's grpc.health.v1 service; exit 0 when SERVING");
ABSL_FLAG(std::string, health_service, "",
          "--check-health: the service to ask about (\"\": the whole server, what readiness asks; "
          "\"liveness\": SERVING while the server runs, through a drain too)");

namespace {

using marrt::CameraIntrinsics;

absl::StatusOr<CameraIntrinsics> ResolveLens(const std::optional<CameraIntrinsics>& known, int width, int height) {
  const std::string calibration = absl::GetFlag(FLAGS_calibration);
  const std::string intrinsics = absl::GetFlag(FLAGS_intrinsics);
  if (!calibration.empty()) return marrt::ReadCalibrationYaml(calibration, width, height);
  if (!intrinsics.empty()) {
    std::vector<std::string> parts = absl::StrSplit(intrinsics, ',');
    double v[4];
    if (parts.size() != 4) return absl::InvalidArgumentError("--intrinsics must be fx,fy,cx,cy");
    for (int i = 0; i < 4; ++i) {
      if (!absl::SimpleAtod(parts[i], &v[i]))
        return absl::InvalidArgumentError("--intrinsics must be four numbers fx,fy,cx,cy");
    }
    CameraIntrinsics cam;
    cam.width = width;
    cam.height = height;
    cam.fx = v[0];
    cam.fy = v[1];
    cam.cx = v[2];
    cam.cy = v[3];
    if (absl::Status st = cam.Check(); !st.ok())
      return absl::InvalidArgumentError(absl::StrCat("--intrinsics: ", st.message()));
    return cam;
  }
  if (known) return *known;
  return absl::InvalidArgumentError("this source needs --calibration FILE or --intrinsics fx,fy,cx,cy");
}

// The lens, and the rolling shutter's readout: --readout-s when given, else the calibration's.
absl::StatusOr<CameraIntrinsics> ResolveCamera(const std::optional<CameraIntrinsics>& known, int width, int height) {
  absl::StatusOr<CameraIntrinsics> cam = ResolveLens(known, width, height);
  const double readout_s = absl::GetFlag(FLAGS_readout_s);
  if (!cam.ok() || readout_s < 0.0) return cam;
  cam->readout_s = readout_s;
  if (absl::Status st = cam->Check(); !st.ok())
    return absl::InvalidArgumentError(absl::StrCat("--readout-s: ", st.message()));
  return cam;
}

int Fail(const absl::Status& status) {
  std::fprintf(stderr, "marrt-client: %s\n", std::string(status.message()).c_str());
  return status.code() == absl::StatusCode::kInvalidArgument ? 2 : 1;
}

marrt::client::ConnectionOptions ConnectionFromFlags() {
  marrt::client::ConnectionOptions options;
  options.address = absl::GetFlag(FLAGS_server);
  options.tls_ca_file = absl::GetFlag(FLAGS_tls_ca);
  options.tls_cert_file = absl::GetFlag(FLAGS_tls_cert);
  options.tls_key_file = absl::GetFlag(FLAGS_tls_key);
  options.tls_server_name = absl::GetFlag(FLAGS_tls_server_name);
  options.token_file = absl::GetFlag(FLAGS_token_file);
  options.max_receive_mb = absl::GetFlag(FLAGS_max_receive_mb);
  options.keepalive_time_s = absl::GetFlag(FLAGS_keepalive_s);
  options.connect_timeout_s = absl::GetFlag(FLAGS_connect_timeout);
  return options;
}

// --scale-height or --scale-chessboard: the metric reference sent with the open message (SCal).
absl::StatusOr<std::optional<marrt::v1::ScaleReference>> ScaleReferenceFromFlags() {
  std::optional<marrt::v1::ScaleReference> reference;
  const double height = absl::GetFlag(FLAGS_scale_height);
  const std::string board = absl::GetFlag(FLAGS_scale_chessboard);
  if (height != 0.0 && !board.empty()) {
    return absl::InvalidArgumentError("--scale_height and --scale_chessboard: give one metric reference, not both");
  }
  if (height != 0.0) {
    reference.emplace();
    reference->mutable_camera_height()->set_height_m(height);
  }
  if (!board.empty()) {
    unsigned columns = 0, rows = 0;
    double square = 0.0;
    char end = 0;
    if (std::sscanf(board.c_str(), "%ux%u:%lf%c", &columns, &rows, &square, &end) != 3) {
      return absl::InvalidArgumentError(
          absl::StrCat("--scale_chessboard: expected CxR:SQUARE_M such as 8x6:0.03, got '", board, "'"));
    }
    reference.emplace();
    marrt::v1::ChessboardScale* chessboard = reference->mutable_chessboard();
    chessboard->set_columns(columns);
    chessboard->set_rows(rows);
    chessboard->set_square_size_m(square);
  }
  return reference;
}

// One entry of --model: a built-in primitive, or an .obj / .ply file read whole.
absl::StatusOr<marrt::v1::VirtualModel> ModelFromName(absl::string_view name, int index, double scale) {
  marrt::v1::VirtualModel model;
  model.set_model_id(absl::StrCat("model", index, "_", std::string(name).substr(std::string(name).rfind('/') + 1)));
  model.set_anchor_id("tap");
  model.set_scale(scale);
  if (name == "cube") {
    model.set_primitive(marrt::v1::PRIMITIVE_CUBE);
  } else if (name == "axes") {
    model.set_primitive(marrt::v1::PRIMITIVE_AXES);
  } else if (name == "grid") {
    model.set_primitive(marrt::v1::PRIMITIVE_GRID);
  } else if (absl::EndsWith(name, ".obj") || absl::EndsWith(name, ".ply")) {
    std::ifstream file{std::string(name), std::ios::binary};
    if (!file) return absl::InvalidArgumentError(absl::StrCat("--model: cannot read '", name, "'"));
    std::stringstream data;
    data << file.rdbuf();
    model.set_mesh_data(data.str());
    model.set_mesh_format(absl::EndsWith(name, ".obj") ? marrt::v1::MESH_FORMAT_OBJ : marrt::v1::MESH_FORMAT_PLY);
  } else {
    return absl::InvalidArgumentError(
        absl::StrCat("--model: '", name, "' is neither cube, axes, grid nor a .obj / .ply file"));
  }
  return model;
}

// --model, sized by --model-scale.
absl::StatusOr<std::vector<marrt::v1::VirtualModel>> ModelsFromFlags() {
  const double model_scale = absl::GetFlag(FLAGS_model_scale);
  if (!(model_scale > 0.0)) return absl::InvalidArgumentError("--model_scale must be positive");
  std::vector<marrt::v1::VirtualModel> models;
  int index = 0;
  for (absl::string_view name : absl::StrSplit(absl::GetFlag(FLAGS_model), ',', absl::SkipEmpty())) {
    absl::StatusOr<marrt::v1::VirtualModel> model = ModelFromName(name, index++, model_scale);
    if (!model.ok()) return model.status();
    models.push_back(*std::move(model));
  }
  return models;
}

// --tap U,V; without it, (-1, -1) (the image centre, once the size is known) when there are models.
absl::StatusOr<std::optional<std::pair<double, double>>> TapFromFlags(bool have_models) {
  const std::string tap = absl::GetFlag(FLAGS_tap);
  if (!tap.empty()) {
    double u = 0.0, v = 0.0;
    char end = 0;
    if (std::sscanf(tap.c_str(), "%lf,%lf%c", &u, &v, &end) != 2) {
      return absl::InvalidArgumentError(absl::StrCat("--tap: expected U,V pixel coordinates, got '", tap, "'"));
    }
    return std::make_optional(std::make_pair(u, v));
  }
  if (have_models) return std::make_optional(std::make_pair(-1.0, -1.0));
  return std::optional<std::pair<double, double>>();
}

absl::StatusOr<marrt::client::TrackClientOptions> TrackOptionsFromFlags() {
  marrt::client::TrackClientOptions options;
  options.fps = absl::GetFlag(FLAGS_fps);
  options.max_rate = absl::GetFlag(FLAGS_max_rate);
  auto encoding = marrt::client::ParseFrameEncoding(absl::GetFlag(FLAGS_encoding));
  if (!encoding.ok()) return encoding.status();
  options.encoder.encoding = *encoding;
  options.encoder.jpeg_quality = absl::GetFlag(FLAGS_jpeg_quality);
  options.session_id = absl::GetFlag(FLAGS_session);
  options.reconnect_attempts = absl::GetFlag(FLAGS_reconnect);
  options.camera_id = absl::GetFlag(FLAGS_camera_id);
  options.send_features = absl::GetFlag(FLAGS_features);
  options.undistort_frames = absl::GetFlag(FLAGS_undistort_frames);
  if (const std::string path = absl::GetFlag(FLAGS_open); !path.empty()) {
    absl::StatusOr<marrt::v1::SessionOpen> open = marrt::client::ReadSessionOpenJson(path);
    if (!open.ok()) return open.status();
    options.open_overrides = *std::move(open);
  }
  auto scale_reference = ScaleReferenceFromFlags();
  if (!scale_reference.ok()) return scale_reference.status();
  options.scale_reference = *std::move(scale_reference);
  options.depth = absl::GetFlag(FLAGS_depth);
  options.map_every = absl::GetFlag(FLAGS_map_every);
  options.composite =
      absl::GetFlag(FLAGS_composite) || !absl::GetFlag(FLAGS_composite_video).empty() || absl::GetFlag(FLAGS_show);
  if (absl::GetFlag(FLAGS_show) && getenv("DISPLAY") == nullptr && getenv("WAYLAND_DISPLAY") == nullptr) {
    return absl::InvalidArgumentError("--show needs a display: neither DISPLAY nor WAYLAND_DISPLAY is set");
  }
  options.composite_jpeg_quality = absl::GetFlag(FLAGS_composite_quality);
  auto models = ModelsFromFlags();
  if (!models.ok()) return models.status();
  options.models = *std::move(models);
  auto tap = TapFromFlags(!options.models.empty());
  if (!tap.ok()) return tap.status();
  options.tap = *tap;
  if (absl::Status st = options.Check(); !st.ok()) return st;
  return options;
}

// marrt-client --ingest URI: the server opens the source; the client records what comes back.
int RunIngest(int width, int height) {
  auto camera = ResolveCamera(std::nullopt, width, height);
  if (!camera.ok()) return Fail(camera.status());
  auto options = TrackOptionsFromFlags();
  if (!options.ok()) return Fail(options.status());
  marrt::v1::IngestRequest request;
  request.set_source(absl::GetFlag(FLAGS_ingest));
  *request.mutable_session() = marrt::client::SessionOpenFor(*options, *camera);
  request.set_max_frames(static_cast<uint64_t>(std::max(0, absl::GetFlag(FLAGS_max_frames))));
  auto recorder = marrt::client::RunRecorder::Create(absl::GetFlag(FLAGS_out));
  if (!recorder.ok()) return Fail(recorder.status());
  auto channel = marrt::client::Connect(ConnectionFromFlags());
  if (!channel.ok()) return Fail(channel.status());
  std::fprintf(stderr, "marrt-client: the server reads %s (%dx%d, fx %.1f)\n", request.source().c_str(), camera->width,
               camera->height, camera->fx);
  marrt::client::ProgressLine progress(static_cast<int>(request.max_frames()), absl::GetFlag(FLAGS_quiet));
  absl::Status record_status;
  const marrt::Stopwatch wall;
  const absl::Status status = marrt::client::IngestOverGrpc(*channel, request, [&](const marrt::v1::TrackResponse& r) {
    if (absl::Status st = (*recorder)->Record(r); !st.ok() && record_status.ok()) record_status = st;
    progress.Update(r, (*recorder)->frame_responses());
  });
  progress.Done();
  if (!status.ok()) return Fail(status);
  if (!record_status.ok()) return Fail(record_status);
  const int frames = (*recorder)->frame_responses();
  if (absl::Status st = (*recorder)->Finish(wall.ElapsedSeconds(), frames); !st.ok()) return Fail(st);
  std::printf("%s", (*recorder)->SummaryText(wall.ElapsedSeconds(), frames).c_str());
  return 0;
}

// marrt-client calibrate: streams the source to the server's Calibrate and writes the YAML.
int RunCalibrate(marrt::client::FrameSource* source) {
  marrt::v1::CalibrationConfig config;
  const std::string type = absl::GetFlag(FLAGS_board_type);
  if (type != "chessboard" && type != "charuco") {
    return Fail(absl::InvalidArgumentError("--board-type must be chessboard or charuco"));
  }
  config.set_board(type == "charuco" ? marrt::v1::BOARD_TYPE_CHARUCO : marrt::v1::BOARD_TYPE_CHESSBOARD);
  unsigned columns = 0, rows = 0;
  if (std::sscanf(absl::GetFlag(FLAGS_board).c_str(), "%ux%u", &columns, &rows) != 2) {
    return Fail(absl::InvalidArgumentError("--board must be CxR, e.g. 9x6"));
  }
  config.set_columns(columns);
  config.set_rows(rows);
  config.set_square_size_m(absl::GetFlag(FLAGS_square));
  config.set_marker_size_m(absl::GetFlag(FLAGS_marker));
  config.set_charuco_dictionary(absl::GetFlag(FLAGS_dictionary));
  config.set_store_as(absl::GetFlag(FLAGS_store_as));
  const std::string out = absl::GetFlag(FLAGS_out);
  if (out.empty()) return Fail(absl::InvalidArgumentError("calibrate needs --out FILE.yaml"));

  auto channel = marrt::client::Connect(ConnectionFromFlags());
  if (!channel.ok()) return Fail(channel.status());
  std::fprintf(stderr, "marrt-client: calibrating from %s (%s %ux%u, %.4f m squares)\n", source->description().c_str(),
               type.c_str(), columns, rows, config.square_size_m());
  const bool quiet = absl::GetFlag(FLAGS_quiet);
  auto result = marrt::client::CalibrateOverGrpc(*channel, config, source, [&](int sent) {
    if (!quiet && sent % 10 == 0) std::fprintf(stderr, "  %d views sent\n", sent);
  });
  if (!result.ok()) return Fail(result.status());
  for (const auto& rejected : result->rejected()) {
    std::printf("view %u rejected: %s\n", rejected.index(), rejected.reason().c_str());
  }
  const auto& cam = result->camera();
  std::printf("calibrated from %u views: fx %.2f fy %.2f cx %.2f cy %.2f, RMS %.3f px\n", result->views_used(),
              cam.fx(), cam.fy(), cam.cx(), cam.cy(), result->rms_px());
  std::ofstream file(out);
  file << result->yaml();
  if (!file) return Fail(absl::UnavailableError(absl::StrCat("cannot write ", out)));
  std::printf("wrote %s\n", out.c_str());
  return 0;
}

enum class Command { kTrack, kCalibrate };

// Sets the usage text and parses the flags of `argc`, `argv` (with dashes already turned into
// underscores); the command is `calibrate` or none.
absl::StatusOr<Command> ParseArgs(int argc, char** argv) {
  absl::SetProgramUsageMessage(
      "marrt-client: stream a camera to marrt-server and save the poses.\n"
      "  marrt-client --server 127.0.0.1:50051 --source synthetic:orbit --out out/run\n"
      "  marrt-client --source DIR|VIDEO --calibration cam.yaml --out out/run\n"
      "  marrt-client --source v4l2:///dev/video0 --calibration cam.yaml --max-frames 300 --out out/cam\n"
      "  marrt-client calibrate --source DIR|VIDEO --board 9x6 --square 0.025 --out cam.yaml");
  absl::FlagsUsageConfig usage;
  usage.version_string = [] { return marrt::VersionString("marrt-client") + "\n"; };
  absl::SetFlagsUsageConfig(usage);
  const std::vector<char*> positional = absl::ParseCommandLine(argc, argv);
  if (positional.size() > 2 || (positional.size() == 2 && std::string(positional[1]) != "calibrate")) {
    return absl::InvalidArgumentError(
        absl::StrCat("unknown command '", positional.back(), "' (marrt-client [calibrate] [flags]; --help)"));
  }
  return positional.size() == 2 ? Command::kCalibrate : Command::kTrack;
}

// marrt-client --check-health: prints the server's health status; 0 when SERVING.
int RunCheckHealth() {
  auto status = marrt::client::CheckHealth(ConnectionFromFlags(), absl::GetFlag(FLAGS_health_service));
  if (!status.ok()) return Fail(status.status());
  std::printf("%s\n", status->c_str());
  return *status == "SERVING" ? 0 : 1;
}

absl::StatusOr<marrt::client::SourceOptions> SourceOptionsFromFlags() {
  marrt::client::SourceOptions source_options;
  source_options.frames = absl::GetFlag(FLAGS_frames);
  if (!absl::StrContains(absl::GetFlag(FLAGS_size), 'x') ||
      std::sscanf(absl::GetFlag(FLAGS_size).c_str(), "%dx%d", &source_options.width, &source_options.height) != 2) {
    return absl::InvalidArgumentError("--size must be WxH, e.g. 640x480");
  }
  source_options.seed = absl::GetFlag(FLAGS_seed);
  source_options.noise_sigma = absl::GetFlag(FLAGS_noise);
  source_options.fps = absl::GetFlag(FLAGS_fps);
  source_options.max_frames = absl::GetFlag(FLAGS_max_frames);
  source_options.capture_timeout_s = absl::GetFlag(FLAGS_capture_timeout);
  return source_options;
}

// Replays the frame read for the size, then the rest (live or not, as the source is).
class Replay final : public marrt::client::FrameSource {
 public:
  Replay(std::optional<marrt::client::SourceFrame> first, marrt::client::FrameSource* rest)
      : first_(std::move(first)), rest_(rest) {}
  absl::StatusOr<std::optional<marrt::client::SourceFrame>> Next() override {
    if (first_) return std::exchange(first_, std::nullopt);
    return rest_->Next();
  }
  int size_hint() const override { return rest_->size_hint(); }
  bool live() const override { return rest_->live(); }
  std::string description() const override { return rest_->description(); }

 private:
  std::optional<marrt::client::SourceFrame> first_;
  marrt::client::FrameSource* rest_;
};

// The camera needs the image size: a source that knows its camera says it; otherwise the first
// frame is read for it into `*first`, to be replayed. (Synthetic sources render on the sending
// thread only: their EGL context stays on one thread.)
absl::StatusOr<cv::Size> SourceImageSize(marrt::client::FrameSource* source,
                                         std::optional<marrt::client::SourceFrame>* first) {
  if (auto known = source->intrinsics()) return cv::Size(known->width, known->height);
  auto peeked = source->Next();
  if (!peeked.ok()) return peeked.status();
  if (!peeked->has_value()) return absl::InvalidArgumentError("--source yields no frames");
  *first = std::move(**peeked);
  return (*first)->image.size();
}

// The camera from the flags or the source, which must be of the source's image size.
absl::StatusOr<CameraIntrinsics> CameraForSource(const marrt::client::FrameSource& source, const cv::Size& size) {
  auto camera = ResolveCamera(source.intrinsics(), size.width, size.height);
  if (!camera.ok()) return camera.status();
  if (camera->width != size.width || camera->height != size.height) {
    return absl::InvalidArgumentError(absl::StrFormat("the calibration is for %dx%d but the source gives %dx%d",
                                                      camera->width, camera->height, size.width, size.height));
  }
  return camera;
}

// --composite-video: the writer of the composited frames, or null without the flag.
absl::StatusOr<std::unique_ptr<marrt::client::VideoWriter>> OpenCompositeVideo(double fps) {
  if (absl::GetFlag(FLAGS_composite_video).empty()) return nullptr;
  return marrt::client::VideoWriter::Open(absl::GetFlag(FLAGS_composite_video), fps);
}

// The recorder of --out, with the source's ground truth written when it has one.
absl::StatusOr<std::unique_ptr<marrt::client::RunRecorder>> OpenRecorder(const marrt::client::FrameSource& source) {
  auto recorder = marrt::client::RunRecorder::Create(absl::GetFlag(FLAGS_out));
  if (!recorder.ok()) return recorder.status();
  if (auto gt = source.ground_truth()) {
    if (absl::Status st = (*recorder)->WriteGroundTruth(*gt); !st.ok()) return st;
  }
  return recorder;
}

// --show: the composited frame in a window.
void ShowComposite(const marrt::v1::TrackResponse& r) {
  const std::string& jpeg = r.composite().data();
  const cv::Mat image =
      cv::imdecode(cv::Mat(1, static_cast<int>(jpeg.size()), CV_8U, const_cast<char*>(jpeg.data())), cv::IMREAD_COLOR);
  if (!image.empty()) {
    cv::imshow("marrt", image);
    cv::waitKey(1);
  }
}

// Where the tap placed the anchor, or why placing it failed.
void ReportAnchor(const marrt::v1::TrackResponse& r) {
  if (r.control().has_anchor_placed()) {
    const auto& t = r.control().anchor_placed().world_from_anchor().translation();
    std::fprintf(stderr, "\nmarrt-client: anchor placed at (%.3f, %.3f, %.3f): %s\n", t.x(), t.y(), t.z(),
                 r.note().c_str());
  } else if (r.has_error() && r.error().field().rfind("control.place_anchor", 0) == 0) {
    std::fprintf(stderr, "\nmarrt-client: %s: %s\n", r.error().field().c_str(), r.error().message().c_str());
  }
}

// After the stream: closes the video, completes the recording and prints the summary.
absl::Status FinishTrack(const marrt::client::StreamSummary& summary, marrt::client::RunRecorder* recorder,
                         marrt::client::VideoWriter* video) {
  if (video != nullptr) {
    if (absl::Status st = video->Close(); !st.ok()) return st;
    std::printf("wrote %s (%d frames)\n", absl::GetFlag(FLAGS_composite_video).c_str(), video->frames());
  }
  std::vector<double> latency_ms;
  for (const auto& latency : summary.latencies) latency_ms.push_back(latency.ms);
  recorder->RecordLatencies(std::move(latency_ms));
  if (absl::Status st = recorder->Finish(summary.wall_s, summary.frames_sent); !st.ok()) return st;
  const std::vector<std::string>& sessions = recorder->session_ids();
  if (sessions.size() > 1) {
    std::printf("sessions %s (reconnected %zu time%s: poses.tum is the first session's, poses.sessionN.tum the rest)\n",
                absl::StrJoin(sessions, ", ").c_str(), sessions.size() - 1, sessions.size() > 2 ? "s" : "");
  }
  std::printf("session %s\n%s", summary.session_id.c_str(),
              recorder->SummaryText(summary.wall_s, summary.frames_sent).c_str());
  if (!absl::GetFlag(FLAGS_out).empty()) {
    std::printf("wrote %s/{poses.tum,frames.jsonl,summary.json}\n", absl::GetFlag(FLAGS_out).c_str());
    if (recorder->map_updates() > 0) {
      std::printf("wrote %s/map.ply (%zu points) and map_keyframes.tum (%zu keyframes) from %d map updates\n",
                  absl::GetFlag(FLAGS_out).c_str(), recorder->map().num_points(), recorder->map().num_keyframes(),
                  recorder->map_updates());
    }
  }
  return absl::OkStatus();
}

// marrt-client [--source ...]: streams the source over Track and records what comes back.
int RunTrack(marrt::client::FrameSource* source) {
  std::optional<marrt::client::SourceFrame> first;
  auto size = SourceImageSize(source, &first);
  if (!size.ok()) return Fail(size.status());
  auto camera = CameraForSource(*source, *size);
  if (!camera.ok()) return Fail(camera.status());

  auto options = TrackOptionsFromFlags();
  if (!options.ok()) return Fail(options.status());
  if (options->tap && options->tap->first < 0.0) {
    options->tap = std::make_pair(0.5 * camera->width, 0.5 * camera->height);
  }
  auto opened_video = OpenCompositeVideo(options->fps);
  if (!opened_video.ok()) return Fail(opened_video.status());
  std::unique_ptr<marrt::client::VideoWriter> video = *std::move(opened_video);
  auto recorder = OpenRecorder(*source);
  if (!recorder.ok()) return Fail(recorder.status());
  auto channel = marrt::client::Connect(ConnectionFromFlags());
  if (!channel.ok()) return Fail(channel.status());

  Replay replay(std::move(first), source);
  const int total = source->size_hint();
  std::fprintf(stderr, "marrt-client: %s -> %s (%dx%d, fx %.1f)\n", source->description().c_str(),
               absl::GetFlag(FLAGS_server).c_str(), camera->width, camera->height, camera->fx);
  marrt::client::ProgressLine progress(total, absl::GetFlag(FLAGS_quiet));
  absl::Status record_status;
  // A reconnect opens a connection of its own (behind a balancer it may reach another server) and
  // waits at most 3 s for it: the backoff between attempts does the rest of the waiting.
  const marrt::client::ChannelFactory reconnect = [] {
    marrt::client::ConnectionOptions connection = ConnectionFromFlags();
    connection.own_connection = true;
    connection.connect_timeout_s = std::min(connection.connect_timeout_s, 3.0);
    return marrt::client::Connect(connection);
  };
  marrt::client::TrackClient client(*channel, *options, reconnect);
  auto summary = client.Run(
      &replay, *camera,
      [&](const marrt::v1::TrackResponse& r) {
        if (r.has_started()) {
          std::fprintf(stderr, "%smarrt-client: session %s camera %s on server %s\n",
                       absl::GetFlag(FLAGS_quiet) ? "" : "\n", r.started().session_id().c_str(),
                       r.started().camera_id().c_str(), r.started().server_id().c_str());
        }
        if (r.has_draining() && options->reconnect_attempts == 0) {
          std::fprintf(stderr, "\nmarrt-client: the server drains (%s): the stream ends in %.1f s (--reconnect 0)\n",
                       r.draining().reason().c_str(), r.draining().grace_s());
        }
        if (absl::Status st = (*recorder)->Record(r); !st.ok() && record_status.ok()) record_status = st;
        if (video && r.has_composite()) {
          if (absl::Status st = video->Write(r.composite().data()); !st.ok() && record_status.ok()) record_status = st;
        }
        if (absl::GetFlag(FLAGS_show) && r.has_composite()) ShowComposite(r);
        ReportAnchor(r);
        progress.Update(r, (*recorder)->frame_responses());
      },
      [](const std::string& event) { std::fprintf(stderr, "\nmarrt-client: %s\n", event.c_str()); });
  progress.Done();
  if (!summary.ok()) return Fail(summary.status());
  if (!record_status.ok()) return Fail(record_status);
  if (absl::Status st = FinishTrack(*summary, recorder->get(), video.get()); !st.ok()) return Fail(st);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  marrt::DashedFlags flags(argc, argv);
  const absl::StatusOr<Command> command = ParseArgs(flags.argc(), flags.argv());
  if (!command.ok()) return Fail(command.status());
  if (absl::GetFlag(FLAGS_check_health)) return RunCheckHealth();
  const absl::StatusOr<marrt::client::SourceOptions> source_options = SourceOptionsFromFlags();
  if (!source_options.ok()) return Fail(source_options.status());
  if (!absl::GetFlag(FLAGS_ingest).empty()) return RunIngest(source_options->width, source_options->height);
  auto source = marrt::client::OpenFrameSource(absl::GetFlag(FLAGS_source), *source_options);
  if (!source.ok()) return Fail(source.status());
  if (*command == Command::kCalibrate) return RunCalibrate(source->get());
  return RunTrack(source->get());
}
