// End to end over real gRPC, as a user runs it: marrt-server as a process on a free loopback
// port, marrt-client streaming a rendered orbit to it, the trajectory checked against the
// renderer's ground truth, health SERVING while up and NOT_SERVING on SIGTERM (liveness SERVING
// through the drain), exit code 0;
// marrt-client capturing a GStreamer source itself (--source testsrc:...) and streaming it.
#include <signal.h>
#include <stdlib.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <thread>

#include <google/protobuf/util/json_util.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "absl/status/statusor.h"
#include "absl/strings/str_format.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "grpc/reflection/v1alpha/reflection.grpc.pb.h"
#include "server/core/register/inserter.h"
#include "server/core/register/mesh.h"
#include "server/core/util/trajectory_io.h"
#include "tests/e2e/child_process.h"
#include "tests/support/test_certificates.h"
#include "tools/eval/gl_matrices.h"
#include "tools/eval/trajectory_metrics.h"
#include "tools/synth/scenario.h"
#include "tools/synth/scene.h"
#include "tools/synth/synthetic_sequence.h"

namespace marrt {
namespace {

namespace fs = std::filesystem;
using testing::ChildProcess;

const std::string kBin = std::string(MARRT_BINARY_DIR) + "/bin/";

std::string MakeTempDir() {
  std::string tmpl = (fs::temp_directory_path() / "marrt_e2e_XXXXXX").string();
  return mkdtemp(tmpl.data());
}

class EndToEnd : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = MakeTempDir();
    StartServer({"--max-sessions", "2"});
  }
  // Starts marrt-server on a free loopback port with `args` (after stopping one already running).
  // With `credentials` (TLS), the test's channel uses them.
  void StartServer(const std::vector<std::string>& args,
                   std::shared_ptr<grpc::ChannelCredentials> credentials = grpc::InsecureChannelCredentials()) {
    StopServer();
    std::vector<std::string> argv = {kBin + "marrt-server", "--listen", "127.0.0.1:0"};
    argv.insert(argv.end(), args.begin(), args.end());
    auto server = ChildProcess::Start(argv, dir_ + "/server.log");
    ASSERT_TRUE(server.has_value());
    server_.emplace(std::move(*server));
    const auto line = server_->WaitForLine("listening on", 20.0);
    ASSERT_TRUE(line.has_value()) << "marrt-server did not start; see " << dir_ << "/server.log";
    address_ = line->substr(line->rfind(' ') + 1);
    channel_ = grpc::CreateChannel(address_, credentials);
    ASSERT_TRUE(channel_->WaitForConnected(std::chrono::system_clock::now() + std::chrono::seconds(10)));
  }
  void StopServer() {
    if (server_) {
      server_->Signal(SIGKILL);
      server_->Wait(5);
      server_.reset();
    }
  }
  void TearDown() override {
    StopServer();
    std::error_code ec;
    if (!HasFailure()) fs::remove_all(dir_, ec);
  }

  grpc::health::v1::HealthCheckResponse::ServingStatus Health(const std::string& service = "") {
    auto stub = grpc::health::v1::Health::NewStub(channel_);
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
    grpc::health::v1::HealthCheckRequest req;
    req.set_service(service);
    grpc::health::v1::HealthCheckResponse resp;
    const grpc::Status st = stub->Check(&ctx, req, &resp);
    EXPECT_TRUE(st.ok()) << st.error_message();
    return resp.status();
  }

  std::optional<int> RunClient(const std::vector<std::string>& extra, double timeout_s, const std::string& log_name) {
    std::vector<std::string> argv = {kBin + "marrt-client", "--server", address_, "--quiet"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    auto client = ChildProcess::Start(argv, dir_ + "/" + log_name);
    if (!client) return std::nullopt;
    return client->Wait(timeout_s);
  }

  std::string dir_;
  std::string address_;
  std::optional<ChildProcess> server_;
  std::shared_ptr<grpc::Channel> channel_;
};

TEST_F(EndToEnd, OrbitOverGrpcMatchesGroundTruthAndServerStopsCleanly) {
  EXPECT_EQ(Health(), grpc::health::v1::HealthCheckResponse::SERVING);

  const std::string out = dir_ + "/orbit";
  const auto code =
      RunClient({"--source", "synthetic:orbit", "--frames", "120", "--max-rate", "--out", out}, 300.0, "client.log");
  ASSERT_TRUE(code.has_value()) << "marrt-client timed out";
  ASSERT_EQ(*code, 0) << "marrt-client failed; see " << dir_ << "/client.log";

  auto gt = ReadTumTrajectory(out + "/groundtruth.tum");
  auto est = ReadTumTrajectory(out + "/poses.tum");
  ASSERT_TRUE(gt.ok()) << gt.status();
  ASSERT_TRUE(est.ok()) << est.status();
  auto report = eval::EvaluateTrajectory(*gt, *est);
  ASSERT_TRUE(report.ok()) << report.status();
  std::cout << "orbit over gRPC: " << eval::ToJson(*report) << "\n";
  EXPECT_EQ(report->gt_frames, 120);
  // Every frame: the first ones ROTATION_ONLY or revised once the map initialised.
  EXPECT_GE(report->tracked_fraction, 0.98);
  EXPECT_LE(report->ate_sim3_percent_of_path, 2.0);

  std::ifstream frames(out + "/frames.jsonl");
  int lines = 0;
  for (std::string line; std::getline(frames, line);) {
    ++lines;
    EXPECT_NE(line.find("\"frame_index\""), std::string::npos);
  }
  EXPECT_EQ(lines, 120);

  // SIGTERM: health goes NOT_SERVING, the process exits 0.
  auto health = grpc::health::v1::Health::NewStub(channel_);
  grpc::ClientContext watch_ctx;
  watch_ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
  grpc::health::v1::HealthCheckRequest req;
  auto watch = health->Watch(&watch_ctx, req);
  grpc::health::v1::HealthCheckResponse status;
  ASSERT_TRUE(watch->Read(&status));
  EXPECT_EQ(status.status(), grpc::health::v1::HealthCheckResponse::SERVING);
  server_->Signal(SIGTERM);
  bool saw_not_serving = false;
  while (watch->Read(&status)) {
    if (status.status() == grpc::health::v1::HealthCheckResponse::NOT_SERVING) saw_not_serving = true;
  }
  watch->Finish();
  EXPECT_TRUE(saw_not_serving);
  const auto exit_code = server_->Wait(20.0);
  ASSERT_TRUE(exit_code.has_value()) << "marrt-server did not exit after SIGTERM";
  EXPECT_EQ(*exit_code, 0);
  server_.reset();
}

// The demo's augmented reality end to end: marrt-client streams the rendered orbit with a cube
// and axes to hang on a tap at the image centre, asks for depth maps and composited frames, and
// saves them with a video. Every composited frame arrives; the model's origin, projected with
// the model-view and projection matrices the server sent, stays on the surface point that was
// tapped (ground truth: the rendered scene's ray cast through the tap, projected with the
// rendered camera), within 2 px median.
// The models of a response drawn alone, on black, with the response's own matrices (no scene,
// no occlusion): where they are in the image. Model ids are marrt-client's (`model0_cube`).
cv::Mat RenderModelsAlone(Inserter* inserter, const v1::TrackResponse& response, int width, int height) {
  std::vector<ModelDraw> draws;
  double near = 0.0, far = 0.0;
  for (const v1::ModelView& m : response.model_views()) {
    Eigen::Matrix4d model_view, projection;
    for (int c = 0; c < 4; ++c) {
      for (int r = 0; r < 4; ++r) {
        model_view(r, c) = m.model_view(4 * c + r);
        projection(r, c) = m.projection(4 * c + r);
      }
    }
    // Standard OpenGL (y up, looking down -z) back to the camera's frame (y down, z forward).
    const Eigen::Matrix4d cam_from_model = Eigen::Vector4d(1, -1, -1, 1).asDiagonal() * model_view;
    draws.push_back({m.model_id(), cam_from_model});
    near = projection(2, 3) / (projection(2, 2) - 1.0);
    far = projection(2, 3) / (projection(2, 2) + 1.0);
  }
  absl::StatusOr<cv::Mat> alone =
      inserter->Composite(cv::Mat::zeros(height, width, CV_8UC3), cv::Mat(), draws, near, far);
  EXPECT_TRUE(alone.ok()) << alone.status();
  return alone.ok() ? *alone : cv::Mat::zeros(height, width, CV_8UC3);
}

TEST_F(EndToEnd, DemoCompositesShowTheModelFixedOnItsAnchor) {
  const std::string out = dir_ + "/ar";
  const int frames = 60;
  const auto code = RunClient({"--source", "synthetic:orbit", "--frames", std::to_string(frames), "--max-rate",
                               "--model", "cube,axes", "--depth", "--composite-video", out + "/ar.avi", "--out", out},
                              300.0, "client_ar.log");
  ASSERT_TRUE(code.has_value()) << "marrt-client timed out";
  ASSERT_EQ(*code, 0) << "marrt-client failed; see " << dir_ << "/client_ar.log";

  int composites = 0, depth_maps = 0;
  for (const auto& entry : fs::directory_iterator(out + "/composite")) composites += entry.path().extension() == ".jpg";
  for (const auto& entry : fs::directory_iterator(out + "/depth")) depth_maps += entry.path().extension() == ".png";
  EXPECT_EQ(composites, frames);
  EXPECT_GE(depth_maps, frames / 2);
  EXPECT_GT(fs::file_size(out + "/ar.avi"), 100000u);
  const cv::Mat first = cv::imread(out + "/composite/000030.jpg");
  EXPECT_EQ(first.cols, 640);
  const cv::Mat depth = cv::imread(out + "/depth/000030.png", cv::IMREAD_UNCHANGED);
  EXPECT_EQ(depth.type(), CV_16U);

  // The responses, and the ground truth of the same rendered sequence (the client's defaults).
  std::vector<v1::TrackResponse> responses;
  std::ifstream lines(out + "/frames.jsonl");
  for (std::string line; std::getline(lines, line);) {
    v1::TrackResponse r;
    ASSERT_TRUE(google::protobuf::util::JsonStringToMessage(line, &r).ok()) << line.substr(0, 200);
    responses.push_back(r);
  }
  ASSERT_EQ(static_cast<int>(responses.size()), frames);
  synth::SynthOptions so;
  so.frames = frames;
  const synth::Scene scene = synth::BuildSceneGeometry(so.seed);
  const CameraIntrinsics camera = synth::SynthIntrinsics(so.width, so.height);
  const synth::Scenario scenario = *synth::ParseScenario(so.scenario);
  auto world_from_cam = [&](int i) { return synth::ScenarioWorldFromCam(scenario, scene, so.seed, i, frames); };

  // The tap is answered before the first frame that carries the model; it was judged on the frame
  // before that one.
  int first_with_model = -1;
  for (int i = 0; i < frames && first_with_model < 0; ++i) {
    if (responses[i].model_views_size() > 0) first_with_model = i;
  }
  ASSERT_GT(first_with_model, 0) << "the anchor was never placed; see " << dir_ << "/client_ar.log";
  const Rigid3d tap_cam = world_from_cam(first_with_model - 1);
  const Eigen::Vector2d ray = camera.PixelToNormalized({0.5 * so.width, 0.5 * so.height});
  const Eigen::Vector3d direction = tap_cam.rotation * Eigen::Vector3d(ray.x(), ray.y(), 1.0);
  const auto hit = scene.RayCast(tap_cam.translation, direction);
  ASSERT_TRUE(hit.has_value());
  const Eigen::Vector3d tapped = tap_cam.translation + hit->t * direction;
  std::vector<double> errors;
  for (int i = first_with_model; i < frames; ++i) {
    ASSERT_EQ(responses[i].model_views_size(), 2) << "frame " << i;
    const cv::Point2d at = eval::ProjectModelOrigin(responses[i].model_views(0), so.width, so.height);
    const Eigen::Vector3d p = world_from_cam(i).Inverse() * tapped;
    const Eigen::Vector2d truth = camera.NormalizedToPixel(p.head<2>() / p.z());
    errors.push_back(std::hypot(at.x - truth.x(), at.y - truth.y()));
  }
  std::sort(errors.begin(), errors.end());
  std::cout << "anchor against ground truth over " << errors.size() << " frames: median " << errors[errors.size() / 2]
            << " px, max " << errors.back() << " px\n";
  EXPECT_LE(errors[errors.size() / 2], 2.0);

  // AR a user can see: in every composited frame with the anchor in view, the models cover at
  // least 1 % of the image where nothing real hides them. Judged against the models drawn alone
  // with the same matrices: a model pixel counts where the composite shows the model's colour.
  absl::StatusOr<std::unique_ptr<Inserter>> inserter = Inserter::Create(camera);
  ASSERT_TRUE(inserter.ok()) << inserter.status();
  ASSERT_TRUE((*inserter)->AddModel("model0_cube", MakeCube(1.0)).ok());
  ASSERT_TRUE((*inserter)->AddModel("model1_axes", MakeAxes(1.0)).ok());
  int judged = 0, hidden = 0;
  double least = 1.0;
  for (int i = first_with_model; i < frames; ++i) {
    const cv::Point2d at = eval::ProjectModelOrigin(responses[i].model_views(0), so.width, so.height);
    const Eigen::Vector3d p = world_from_cam(i).Inverse() * tapped;
    if (p.z() <= 0.0 || at.x < 0 || at.y < 0 || at.x >= so.width || at.y >= so.height) continue;
    // In view: no real surface lies between the camera and the anchor (ground truth by ray casting).
    const Eigen::Vector3d centre = world_from_cam(i).translation;
    const auto blocker = scene.RayCast(centre, tapped - centre);
    if (blocker && blocker->t < 0.97) {
      ++hidden;
      continue;
    }
    const cv::Mat composite = cv::imread(out + "/composite/" + absl::StrFormat("%06d.jpg", i));
    ASSERT_FALSE(composite.empty()) << "frame " << i;
    const cv::Mat alone = RenderModelsAlone(inserter->get(), responses[i], so.width, so.height);
    int shown = 0;
    for (int v = 0; v < so.height; ++v) {
      for (int u = 0; u < so.width; ++u) {
        const cv::Vec3b m = alone.at<cv::Vec3b>(v, u), c = composite.at<cv::Vec3b>(v, u);
        if (m == cv::Vec3b(0, 0, 0)) continue;
        int diff = 0;
        for (int k = 0; k < 3; ++k) diff = std::max(diff, std::abs(int{m[k]} - int{c[k]}));
        shown += diff <= 40 ? 1 : 0;
      }
    }
    const double fraction = shown / static_cast<double>(so.width * so.height);
    EXPECT_GE(fraction, 0.01) << "frame " << i << ": the models show over " << 100.0 * fraction << " % of the image";
    least = std::min(least, fraction);
    ++judged;
  }
  std::cout << "models shown over at least " << 100.0 * least << " % of the image in " << judged
            << " composited frames with the anchor in view (" << hidden << " more with it behind a real surface)\n";
  EXPECT_GE(judged, 10);
}

TEST_F(EndToEnd, SigtermFinishesOpenStreamsAndExitsZero) {
  // A client streaming slowly is mid-session when the server is told to stop; with --reconnect 0
  // it does not move when told, so the server ends its stream after the grace.
  std::vector<std::string> argv = {kBin + "marrt-client",
                                   "--server",
                                   address_,
                                   "--quiet",
                                   "--source",
                                   "synthetic:orbit",
                                   "--frames",
                                   "200",
                                   "--size",
                                   "320x240",
                                   "--fps",
                                   "5",
                                   "--reconnect",
                                   "0",
                                   "--out",
                                   dir_ + "/slow"};
  auto client = ChildProcess::Start(argv, dir_ + "/client_slow.log");
  ASSERT_TRUE(client.has_value());
  // Wait until the session has answered a few frames.
  bool streaming = false;
  for (int i = 0; i < 200 && !streaming; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    std::ifstream frames(dir_ + "/slow/frames.jsonl");
    int lines = 0;
    for (std::string line; std::getline(frames, line);) ++lines;
    streaming = lines >= 3;
  }
  ASSERT_TRUE(streaming) << "the client never got going; see " << dir_ << "/client_slow.log";
  EXPECT_EQ(Health("liveness"), grpc::health::v1::HealthCheckResponse::SERVING);
  server_->Signal(SIGTERM);
  // While it drains (the stream still open): readiness fails, liveness holds.
  bool not_ready = false;
  for (int i = 0; i < 100 && !not_ready; ++i) {
    not_ready = Health() == grpc::health::v1::HealthCheckResponse::NOT_SERVING;
    if (!not_ready) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_TRUE(not_ready);
  EXPECT_EQ(Health("liveness"), grpc::health::v1::HealthCheckResponse::SERVING);
  const auto server_code = server_->Wait(20.0);
  ASSERT_TRUE(server_code.has_value()) << "marrt-server did not exit after SIGTERM with a stream open";
  EXPECT_EQ(*server_code, 0);
  server_.reset();
  // The client's stream was finished by the server (not cut): it says so and exits non-zero.
  const auto client_code = client->Wait(20.0);
  ASSERT_TRUE(client_code.has_value());
  EXPECT_NE(*client_code, 0);
  std::ifstream log(dir_ + "/client_slow.log");
  const std::string text((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("shutting down"), std::string::npos) << text;
  // It was told first (a drain notice with the grace), and kept streaming as --reconnect 0 says.
  EXPECT_NE(text.find("the server drains (the server is shutting down (SIGTERM)): the stream ends in"),
            std::string::npos)
      << text;
}

// The services server reflection lists through `channel` (with a bearer token when given), or
// the call's error.
absl::StatusOr<std::set<std::string>> ReflectedServices(const std::shared_ptr<grpc::Channel>& channel,
                                                        const std::string& token = "") {
  auto stub = grpc::reflection::v1alpha::ServerReflection::NewStub(channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  if (!token.empty()) ctx.AddMetadata("authorization", "Bearer " + token);
  auto stream = stub->ServerReflectionInfo(&ctx);
  grpc::reflection::v1alpha::ServerReflectionRequest request;
  request.set_list_services("");
  stream->Write(request);
  stream->WritesDone();
  grpc::reflection::v1alpha::ServerReflectionResponse response;
  std::set<std::string> services;
  while (stream->Read(&response)) {
    for (const auto& s : response.list_services_response().service()) services.insert(s.name());
  }
  const grpc::Status status = stream->Finish();
  if (!status.ok()) return absl::Status(static_cast<absl::StatusCode>(status.error_code()), status.error_message());
  return services;
}

TEST_F(EndToEnd, ReflectionListsTheServices) {
  const absl::StatusOr<std::set<std::string>> services = ReflectedServices(channel_);
  ASSERT_TRUE(services.ok()) << services.status();
  EXPECT_TRUE(services->count("marrt.v1.MarrtService")) << "reflection lists " << services->size() << " services";
  EXPECT_TRUE(services->count("grpc.health.v1.Health"));
}

TEST_F(EndToEnd, ImageFolderWithCalibrationStreamsAndBadIntrinsicsAreReported) {
  // A folder of rendered images with its calibration file, as a user would have.
  auto synth = ChildProcess::Start(
      {kBin + "marrt-synth", "--scenario", "orbit", "--frames", "2", "--size", "640x480", "--out", dir_ + "/seq"},
      dir_ + "/synth.log");
  ASSERT_TRUE(synth.has_value());
  ASSERT_EQ(synth->Wait(60.0).value_or(-1), 0);
  const auto ok = RunClient({"--source", dir_ + "/seq/images", "--calibration", dir_ + "/seq/calibration.yaml",
                             "--encoding", "png", "--out", dir_ + "/ok"},
                            60.0, "client_ok.log");
  EXPECT_EQ(ok.value_or(-1), 0);

  const auto bad =
      RunClient({"--source", dir_ + "/seq/images", "--intrinsics", "500,500,900,240"}, 30.0, "client_bad.log");
  ASSERT_TRUE(bad.has_value());
  EXPECT_NE(*bad, 0);
  std::ifstream log(dir_ + "/client_bad.log");
  const std::string text((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("cx"), std::string::npos) << text;
  EXPECT_EQ(Health(), grpc::health::v1::HealthCheckResponse::SERVING);
}

// The client captures through GStreamer itself (the server's ingest library, linked into the
// client) and streams the frames over Track: a live test pattern, every frame answered.
TEST_F(EndToEnd, ClientCapturesAGStreamerSourceAndStreamsIt) {
  const std::string out = dir_ + "/testsrc";
  const auto code = RunClient({"--source", "testsrc:width=320,height=240,fps=30,pattern=ball", "--intrinsics",
                               "277,277,160,120", "--max-frames", "20", "--max-rate", "--out", out},
                              120.0, "client_testsrc.log");
  ASSERT_TRUE(code.has_value()) << "marrt-client timed out";
  ASSERT_EQ(*code, 0) << "marrt-client failed; see " << dir_ << "/client_testsrc.log";
  std::ifstream frames(out + "/frames.jsonl");
  int lines = 0;
  double last_t = -1.0;
  for (std::string line; std::getline(frames, line);) {
    ++lines;
    EXPECT_NE(line.find("\"state\""), std::string::npos) << line;
    EXPECT_EQ(line.find("REJECTED"), std::string::npos) << line;
    const size_t at = line.find("\"timestamp_s\":");
    ASSERT_NE(at, std::string::npos) << line;
    const double t = std::stod(line.substr(at + 14));
    EXPECT_GT(t, last_t) << "capture times increase";
    last_t = t;
  }
  EXPECT_EQ(lines, 20);
  std::ifstream log(dir_ + "/client_testsrc.log");
  const std::string text((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("GStreamer testsrc:"), std::string::npos) << text;

  // A source that cannot open: a clear error naming it, a non-zero exit, the server unharmed.
  const auto bad =
      RunClient({"--source", "v4l2:///dev/video99", "--intrinsics", "277,277,160,120"}, 60.0, "client_bad_source.log");
  ASSERT_TRUE(bad.has_value());
  EXPECT_NE(*bad, 0);
  std::ifstream bad_log(dir_ + "/client_bad_source.log");
  const std::string bad_text((std::istreambuf_iterator<char>(bad_log)), std::istreambuf_iterator<char>());
  EXPECT_NE(bad_text.find("/dev/video99"), std::string::npos) << bad_text;
  EXPECT_EQ(Health(), grpc::health::v1::HealthCheckResponse::SERVING);
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// The README's "run it on a network" recipe, as processes: marrt-server with TLS and tokens,
// marrt-client with the CA and a token file.
TEST_F(EndToEnd, TlsAndTokensFromTheCommandLine) {
  const testing::TestCertificates& c = testing::TestCertificates::Get();
  ASSERT_TRUE(c.ok()) << "openssl failed; see " << c.Path("openssl.log");
  const std::string tokens = dir_ + "/tokens.txt";
  std::ofstream(tokens) << "# token principal\ne2e-token-0123456789abcdef e2e\n";
  const std::string token_file = dir_ + "/client.token";
  std::ofstream(token_file) << "e2e-token-0123456789abcdef\n";
  const std::string wrong_file = dir_ + "/wrong.token";
  std::ofstream(wrong_file) << "e2e-token-0123456789abcdeX\n";
  grpc::SslCredentialsOptions ssl;
  ssl.pem_root_certs = c.Pem("ca.pem");
  StartServer({"--tls-cert", c.Path("server.pem"), "--tls-key", c.Path("server.key"), "--auth-tokens", tokens},
              grpc::SslCredentials(ssl));
  EXPECT_EQ(Health(), grpc::health::v1::HealthCheckResponse::SERVING) << "probes need no token";

  const auto health = RunClient({"--check-health", "--tls-ca", c.Path("ca.pem")}, 30.0, "client_health.log");
  ASSERT_TRUE(health.has_value());
  EXPECT_EQ(*health, 0) << ReadText(dir_ + "/client_health.log");

  const std::string out = dir_ + "/tls_run";
  const std::vector<std::string> stream = {"--source",   "synthetic:orbit", "--frames",      "12", "--size", "320x240",
                                           "--max-rate", "--tls-ca",        c.Path("ca.pem")};
  std::vector<std::string> with_token = stream;
  with_token.insert(with_token.end(), {"--token-file", token_file, "--out", out});
  const auto ok = RunClient(with_token, 120.0, "client_tls.log");
  ASSERT_TRUE(ok.has_value());
  EXPECT_EQ(*ok, 0) << ReadText(dir_ + "/client_tls.log");
  const std::string summary = ReadText(out + "/summary.json");
  EXPECT_NE(summary.find("\"frame_responses\": 12"), std::string::npos) << summary;

  std::vector<std::string> wrong = stream;
  wrong.insert(wrong.end(), {"--token-file", wrong_file});
  const auto refused = RunClient(wrong, 60.0, "client_wrong_token.log");
  ASSERT_TRUE(refused.has_value());
  EXPECT_NE(*refused, 0);
  EXPECT_NE(ReadText(dir_ + "/client_wrong_token.log").find("not valid"), std::string::npos)
      << ReadText(dir_ + "/client_wrong_token.log");

  // Plaintext against the TLS port does not connect.
  const auto plain = RunClient({"--check-health", "--connect-timeout", "3"}, 30.0, "client_plain.log");
  ASSERT_TRUE(plain.has_value());
  EXPECT_NE(*plain, 0);
  EXPECT_NE(ReadText(dir_ + "/server.log").find("principal=e2e"), std::string::npos) << "the principal is logged";
  // Reflection is guarded by the token too (the call is cancelled without it).
  EXPECT_FALSE(ReflectedServices(channel_).ok());
  const absl::StatusOr<std::set<std::string>> services = ReflectedServices(channel_, "e2e-token-0123456789abcdef");
  ASSERT_TRUE(services.ok()) << services.status();
  EXPECT_TRUE(services->count("marrt.v1.MarrtService"));
}

// A client killed mid-stream costs its slot only until the server notices, not for good.
TEST_F(EndToEnd, AKilledClientFreesItsSlot) {
  StartServer({"--max-sessions", "1"});
  std::vector<std::string> argv = {kBin + "marrt-client",
                                   "--server",
                                   address_,
                                   "--quiet",
                                   "--source",
                                   "synthetic:orbit",
                                   "--frames",
                                   "300",
                                   "--size",
                                   "320x240",
                                   "--fps",
                                   "10"};
  auto victim = ChildProcess::Start(argv, dir_ + "/client_killed.log");
  ASSERT_TRUE(victim.has_value());
  // Wait until its session holds the one slot (a second session is refused), then kill it. The
  // client renders its first frame before it connects: on a loaded 2-core machine that took
  // more than 10 s once.
  bool held = false;
  for (int attempt = 0; attempt < 600 && !held; ++attempt) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    held = ReadText(dir_ + "/server.log").find("opened (") != std::string::npos;
  }
  ASSERT_TRUE(held) << ReadText(dir_ + "/server.log");
  victim->Signal(SIGKILL);
  victim->Wait(5);
  const auto start = std::chrono::steady_clock::now();
  const auto next = RunClient({"--source", "synthetic:orbit", "--frames", "6", "--size", "320x240", "--max-rate"}, 60.0,
                              "client_after_kill.log");
  ASSERT_TRUE(next.has_value());
  EXPECT_EQ(*next, 0) << ReadText(dir_ + "/client_after_kill.log");
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 30.0);
}

TEST_F(EndToEnd, EveryBinaryPrintsItsVersion) {
  for (const std::string name : {"marrt-server", "marrt-client", "marrt-synth", "marrt-eval", "marrt-bench"}) {
    if (!std::filesystem::exists(kBin + name)) continue;  // marrt-bench is optional
    auto child = ChildProcess::Start({kBin + name, "--version"});
    ASSERT_TRUE(child.has_value()) << name;
    const auto line = child->WaitForLine(name, 10.0);
    ASSERT_TRUE(line.has_value()) << name << " printed no version";
    EXPECT_NE(line->find(name + " 0."), std::string::npos) << *line;
    EXPECT_NE(line->find("(git "), std::string::npos) << *line;
    EXPECT_EQ(child->Wait(10.0), 0) << name;
  }
}

// --config with flags overriding it, --print-config, JSON logs with the session's fields, and
// the client's --open (a SessionOpen as JSON) reaching a pipeline option no flag names.
TEST_F(EndToEnd, ConfigFileJsonLogsAndOpenFile) {
  const std::string config = dir_ + "/marrt.yaml";
  std::ofstream(config) << "max-sessions: 3\nmax-fps-per-session: 100\nlog-format: json\n"
                           "session_defaults:\n  tracker:\n    max_features: 60\n";
  const std::string printed = dir_ + "/print_config.txt";
  ASSERT_EQ(
      std::system((kBin + "marrt-server --config " + config + " --max-sessions 5 --print-config > " + printed + " 2>&1")
                      .c_str()),
      0)
      << ReadText(printed);
  const std::string effective = ReadText(printed);
  EXPECT_NE(effective.find("max-sessions: \"5\""), std::string::npos) << "the flag wins: " << effective;
  EXPECT_NE(effective.find("max-fps-per-session: \"100\""), std::string::npos) << effective;
  EXPECT_NE(effective.find("\"max_features\":60"), std::string::npos) << effective;

  const std::string typo = dir_ + "/typo.yaml";
  std::ofstream(typo) << "max-sesions: 3\n";
  const int rc = std::system((kBin + "marrt-server --config " + typo + " > " + dir_ + "/typo.log 2>&1").c_str());
  EXPECT_EQ(WEXITSTATUS(rc), 2);
  EXPECT_NE(ReadText(dir_ + "/typo.log").find("unknown key 'max-sesions'"), std::string::npos)
      << ReadText(dir_ + "/typo.log");

  StartServer({"--config", config});
  const std::string open = dir_ + "/open.json";
  std::ofstream(open) << R"({"options": {"tracker": {"max_features": 40}}})";
  const std::string out = dir_ + "/open_run";
  const auto ok = RunClient({"--source", "synthetic:orbit", "--frames", "10", "--size", "320x240", "--max-rate",
                             "--open", open, "--out", out},
                            120.0, "client_open.log");
  ASSERT_TRUE(ok.has_value());
  ASSERT_EQ(*ok, 0) << ReadText(dir_ + "/client_open.log");
  std::ifstream frames(out + "/frames.jsonl");
  int lines = 0;
  for (std::string line; std::getline(frames, line);) {
    ++lines;
    const size_t at = line.find("\"features\":");
    if (at == std::string::npos) continue;  // no features counted on this frame
    EXPECT_LE(std::stoi(line.substr(at + 11)), 40) << "the open file's max_features";
  }
  EXPECT_EQ(lines, 10);

  const std::string bad_open = dir_ + "/bad_open.json";
  std::ofstream(bad_open) << R"({"options": {"tracker": {"max_featres": 40}}})";
  const auto bad =
      RunClient({"--source", "synthetic:orbit", "--frames", "3", "--open", bad_open}, 60.0, "client_bad_open.log");
  ASSERT_TRUE(bad.has_value());
  EXPECT_NE(*bad, 0);
  EXPECT_NE(ReadText(dir_ + "/client_bad_open.log").find("max_featres"), std::string::npos)
      << ReadText(dir_ + "/client_bad_open.log");

  // Every server line is one JSON object; the session's carry its fields.
  StopServer();
  std::ifstream log(dir_ + "/server.log");
  int json_lines = 0, session_lines = 0;
  bool closed = false;
  for (std::string line; std::getline(log, line);) {
    if (line.empty()) continue;
    EXPECT_EQ(line.front(), '{') << line;
    EXPECT_EQ(line.back(), '}') << line;
    ++json_lines;
    if (line.find("\"session\":\"") != std::string::npos && line.find("\"peer\":\"") != std::string::npos) {
      ++session_lines;
      closed = closed || line.find(" closed (OK): 10 frames") != std::string::npos;
    }
  }
  EXPECT_GT(json_lines, 3);
  EXPECT_GE(session_lines, 2);
  EXPECT_TRUE(closed) << "the session's closing line with its totals";
}

}  // namespace
}  // namespace marrt
