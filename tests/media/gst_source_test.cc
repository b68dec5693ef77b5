// Pins GstFrameSource (media/gst_source.h, thesis 4.2.1 FraGra) on real pipelines: a
// videotestsrc, a file encoded at test time, and an RTSP server on loopback that is stopped and
// restarted under a connected source. Every wait is bounded.
#include "media/gst_source.h"

#include <gmock/gmock.h>
#include <gst/gst.h>
#include <gst/rtsp-server/rtsp-server.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <thread>

#include "absl/strings/str_cat.h"
#include "media/gst_runtime.h"
#include "server/core/util/field_error.h"
#include "tests/media/gst_test_media.h"

namespace marrt {
namespace {

using ::testing::AnyOf;
using ::testing::HasSubstr;
using Clock = std::chrono::steady_clock;
using testing::MakeTempDir;

double SecondsSince(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

class GstSourceTest : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_TRUE(EnsureGstreamerInitialized().ok()); }
};

// An RTSP server on 127.0.0.1 serving a live 320x240 MJPEG test pattern at /test, with its own
// GMainContext on its own thread.
class LoopbackRtspServer {
 public:
  explicit LoopbackRtspServer(int port) {
    context_ = g_main_context_new();
    loop_ = g_main_loop_new(context_, FALSE);
    server_ = gst_rtsp_server_new();
    gst_rtsp_server_set_address(server_, "127.0.0.1");
    gst_rtsp_server_set_service(server_, std::to_string(port).c_str());
    GstRTSPMountPoints* mounts = gst_rtsp_server_get_mount_points(server_);
    GstRTSPMediaFactory* factory = gst_rtsp_media_factory_new();
    gst_rtsp_media_factory_set_launch(
        factory,
        "( videotestsrc is-live=true pattern=smpte ! "
        "video/x-raw,format=I420,width=320,height=240,framerate=30/1 ! jpegenc ! rtpjpegpay name=pay0 pt=96 )");
    gst_rtsp_media_factory_set_shared(factory, TRUE);
    gst_rtsp_mount_points_add_factory(mounts, "/test", factory);
    g_object_unref(mounts);
    GError* error = nullptr;
    source_ = gst_rtsp_server_create_source(server_, nullptr, &error);
    if (source_ == nullptr) {
      error_ = error != nullptr ? error->message : "cannot create the server socket";
      if (error != nullptr) g_error_free(error);
      return;
    }
    g_source_attach(source_, context_);
    port_ = gst_rtsp_server_get_bound_port(server_);
    thread_ = std::thread([this] {
      g_main_context_push_thread_default(context_);
      g_main_loop_run(loop_);
      g_main_context_pop_thread_default(context_);
    });
  }

  ~LoopbackRtspServer() { Stop(); }

  // Closes every client and the listening socket, from the server's own thread.
  void Stop() {
    if (thread_.joinable()) {
      GSource* idle = g_idle_source_new();
      g_source_set_callback(
          idle,
          [](gpointer data) -> gboolean {
            auto* self = static_cast<LoopbackRtspServer*>(data);
            gst_rtsp_server_client_filter(
                self->server_, [](GstRTSPServer*, GstRTSPClient*, gpointer) { return GST_RTSP_FILTER_REMOVE; },
                nullptr);
            GstRTSPSessionPool* pool = gst_rtsp_server_get_session_pool(self->server_);
            gst_rtsp_session_pool_filter(
                pool, [](GstRTSPSessionPool*, GstRTSPSession*, gpointer) { return GST_RTSP_FILTER_REMOVE; }, nullptr);
            g_object_unref(pool);
            g_source_destroy(self->source_);
            g_main_loop_quit(self->loop_);
            return G_SOURCE_REMOVE;
          },
          this, nullptr);
      g_source_attach(idle, context_);
      g_source_unref(idle);
      thread_.join();
    }
    if (source_ != nullptr) g_source_unref(source_);
    source_ = nullptr;
    if (server_ != nullptr) g_object_unref(server_);
    server_ = nullptr;
    if (loop_ != nullptr) g_main_loop_unref(loop_);
    loop_ = nullptr;
    if (context_ != nullptr) g_main_context_unref(context_);
    context_ = nullptr;
  }

  int port() const { return port_; }
  const std::string& error() const { return error_; }

 private:
  GMainContext* context_ = nullptr;
  GMainLoop* loop_ = nullptr;
  GstRTSPServer* server_ = nullptr;
  GSource* source_ = nullptr;
  std::thread thread_;
  int port_ = 0;
  std::string error_;
};

// Pulls frames until `count` arrived or `budget_s` passed; DeadlineExceeded is "try again".
int PullFrames(GstFrameSource& source, int count, double budget_s, int min_connection = 0) {
  const Clock::time_point start = Clock::now();
  int received = 0;
  while (received < count && SecondsSince(start) < budget_s) {
    absl::StatusOr<std::optional<CapturedFrame>> frame = source.Next(0.25);
    if (!frame.ok()) {
      EXPECT_TRUE(absl::IsDeadlineExceeded(frame.status())) << frame.status();
      if (!absl::IsDeadlineExceeded(frame.status())) return received;
      continue;
    }
    if (!frame->has_value()) return received;
    if ((*frame)->connection >= min_connection) ++received;
  }
  return received;
}

TEST_F(GstSourceTest, TestPatternDeliversFramesOfTheRequestedSizeFormatAndOrder) {
  SourceOptions options;
  options.target = DecodeTarget::kBgr;
  absl::StatusOr<std::unique_ptr<GstFrameSource>> source =
      GstFrameSource::Open("testsrc:width=320,height=240,fps=60", options);
  ASSERT_TRUE(source.ok()) << source.status();
  EXPECT_TRUE((*source)->stats().live);
  double last_timestamp = -1.0;
  for (int i = 0; i < 10; ++i) {
    absl::StatusOr<std::optional<CapturedFrame>> frame = (*source)->Next(2.0);
    ASSERT_TRUE(frame.ok()) << frame.status();
    ASSERT_TRUE(frame->has_value());
    EXPECT_EQ((*frame)->image.cols, 320);
    EXPECT_EQ((*frame)->image.rows, 240);
    EXPECT_EQ((*frame)->image.type(), CV_8UC3);
    EXPECT_EQ((*frame)->index, i);
    EXPECT_GT((*frame)->timestamp_s, last_timestamp);
    last_timestamp = (*frame)->timestamp_s;
  }
  EXPECT_EQ((*source)->stats().frames_delivered, 10);
}

TEST_F(GstSourceTest, FiniteTestPatternEndsAfterItsBuffers) {
  absl::StatusOr<std::unique_ptr<GstFrameSource>> source =
      GstFrameSource::Open("testsrc:width=64,height=48,num-buffers=4,live=false", SourceOptions{});
  ASSERT_TRUE(source.ok()) << source.status();
  EXPECT_FALSE((*source)->stats().live);
  for (int i = 0; i < 4; ++i) {
    absl::StatusOr<std::optional<CapturedFrame>> frame = (*source)->Next(2.0);
    ASSERT_TRUE(frame.ok() && frame->has_value()) << i;
    EXPECT_EQ((*frame)->image.type(), CV_8UC1);
  }
  for (int i = 0; i < 2; ++i) {
    absl::StatusOr<std::optional<CapturedFrame>> end = (*source)->Next(2.0);
    ASSERT_TRUE(end.ok()) << end.status();
    EXPECT_FALSE(end->has_value());
  }
}

TEST_F(GstSourceTest, RawPipelineGetsTheStandardTailAndIsFiniteWhenNotLive) {
  absl::StatusOr<std::unique_ptr<GstFrameSource>> source =
      GstFrameSource::Open("gst:videotestsrc num-buffers=5 ! video/x-raw,width=160,height=120", SourceOptions{});
  ASSERT_TRUE(source.ok()) << source.status();
  EXPECT_FALSE((*source)->stats().live);
  int frames = 0;
  while (true) {
    absl::StatusOr<std::optional<CapturedFrame>> frame = (*source)->Next(2.0);
    ASSERT_TRUE(frame.ok()) << frame.status();
    if (!frame->has_value()) break;
    EXPECT_EQ((*frame)->image.size(), cv::Size(160, 120));
    ++frames;
  }
  EXPECT_EQ(frames, 5);
}

TEST_F(GstSourceTest, RawPipelineWithItsOwnAppsinkIsDetectedLive) {
  absl::StatusOr<std::unique_ptr<GstFrameSource>> source = GstFrameSource::Open(
      "gst:videotestsrc is-live=true ! video/x-raw,width=160,height=120 ! videoconvert ! appsink name=sink",
      SourceOptions{});
  ASSERT_TRUE(source.ok()) << source.status();
  EXPECT_TRUE((*source)->stats().live);
  EXPECT_EQ(PullFrames(**source, 3, 5.0), 3);
}

TEST_F(GstSourceTest, EncodedFileIsReadFrameByFrameThenEnds) {
  const std::filesystem::path dir = MakeTempDir();
  ASSERT_FALSE(dir.empty());
  const std::filesystem::path file = dir / "bars.avi";
  ASSERT_EQ(testing::EncodeTestClip(file, 30, 320, 240), "");
  SourceOptions options;
  options.target = DecodeTarget::kBgr;
  absl::StatusOr<std::unique_ptr<GstFrameSource>> source =
      GstFrameSource::Open(absl::StrCat("file://", file.string()), options);
  ASSERT_TRUE(source.ok()) << source.status();
  EXPECT_FALSE((*source)->stats().live);
  int frames = 0;
  while (frames < 100) {
    absl::StatusOr<std::optional<CapturedFrame>> frame = (*source)->Next(5.0);
    ASSERT_TRUE(frame.ok()) << frame.status();
    if (!frame->has_value()) break;
    const cv::Mat& image = (*frame)->image;
    ASSERT_EQ(image.size(), cv::Size(320, 240));
    EXPECT_NEAR((*frame)->timestamp_s, frames / 30.0, 1e-3);
    // SMPTE bars: the first of seven bars is white (grey), the second yellow, the fourth green.
    const cv::Vec3b white = image.at<cv::Vec3b>(40, 320 / 14), yellow = image.at<cv::Vec3b>(40, 3 * 320 / 14),
                    green = image.at<cv::Vec3b>(40, 7 * 320 / 14);
    EXPECT_GT(white[0], 170);
    EXPECT_NEAR(white[1], white[0], 12);
    EXPECT_NEAR(white[2], white[0], 12);
    EXPECT_LT(yellow[0], 40);
    EXPECT_GT(yellow[1], 160);
    EXPECT_GT(yellow[2], 160);
    EXPECT_LT(green[0], 40);
    EXPECT_GT(green[1], 160);
    EXPECT_LT(green[2], 40);
    ++frames;
  }
  EXPECT_EQ(frames, 30);
  absl::StatusOr<std::optional<CapturedFrame>> after = (*source)->Next(1.0);
  ASSERT_TRUE(after.ok());
  EXPECT_FALSE(after->has_value());
  std::filesystem::remove_all(dir);
}

TEST_F(GstSourceTest, RtspSourceReceivesFramesAndReconnectsAfterTheServerRestarts) {
  auto server = std::make_unique<LoopbackRtspServer>(0);
  ASSERT_EQ(server->error(), "");
  const int port = server->port();
  ASSERT_GT(port, 0);
  SourceOptions options;
  options.live_stall_timeout_s = 1.0;
  options.reconnect_backoff_initial_s = 0.1;
  options.reconnect_backoff_max_s = 0.4;
  options.max_consecutive_reconnects = 0;
  const std::string uri = absl::StrCat("rtsp://127.0.0.1:", port, "/test");
  const Clock::time_point open_start = Clock::now();
  absl::StatusOr<std::unique_ptr<GstFrameSource>> source = GstFrameSource::Open(uri, options);
  ASSERT_TRUE(source.ok()) << source.status();
  const double open_s = SecondsSince(open_start);
  EXPECT_EQ(PullFrames(**source, 10, 10.0), 10);

  server->Stop();
  server.reset();
  // Frames stop: within a bounded time Next() times out (the source is stalled or reconnecting).
  const Clock::time_point stop_time = Clock::now();
  bool stalled = false;
  while (!stalled && SecondsSince(stop_time) < 10.0) {
    absl::StatusOr<std::optional<CapturedFrame>> frame = (*source)->Next(0.3);
    if (!frame.ok()) {
      ASSERT_TRUE(absl::IsDeadlineExceeded(frame.status())) << frame.status();
      stalled = true;
    }
  }
  ASSERT_TRUE(stalled);
  // Let a few reconnect attempts fail against the closed port.
  const Clock::time_point down_start = Clock::now();
  while (SecondsSince(down_start) < 1.5) {
    absl::StatusOr<std::optional<CapturedFrame>> frame = (*source)->Next(0.3);
    ASSERT_TRUE(!frame.ok() && absl::IsDeadlineExceeded(frame.status())) << "a frame while the server is down";
  }

  server = std::make_unique<LoopbackRtspServer>(port);
  ASSERT_EQ(server->error(), "") << "cannot restart the RTSP server on port " << port;
  const Clock::time_point restart_time = Clock::now();
  EXPECT_EQ(PullFrames(**source, 10, 20.0, /*min_connection=*/1), 10);
  const double reconnect_s = SecondsSince(restart_time);
  const SourceStats& stats = (*source)->stats();
  EXPECT_EQ(stats.reconnects, 1);
  EXPECT_GE(stats.reconnect_attempts, 2);
  std::cout << "rtsp: open " << open_s << " s; outage " << stats.last_outage_s << " s; first 10 frames " << reconnect_s
            << " s after the restart; " << stats.reconnect_attempts << " attempts; " << stats.frames_delivered
            << " frames; last error: " << stats.last_error << "\n";
}

TEST_F(GstSourceTest, LiveSourceThatEndsIsRebuilt) {
  SourceOptions options;
  options.reconnect_backoff_initial_s = 0.05;
  absl::StatusOr<std::unique_ptr<GstFrameSource>> source =
      GstFrameSource::Open("testsrc:width=64,height=48,fps=100,num-buffers=3", options);
  ASSERT_TRUE(source.ok()) << source.status();
  EXPECT_EQ(PullFrames(**source, 3, 5.0, /*min_connection=*/1), 3);
  EXPECT_GE((*source)->stats().reconnects, 1);
  EXPECT_THAT((*source)->stats().last_error, HasSubstr("ended"));
}

TEST_F(GstSourceTest, StalledLiveSourceIsRebuilt) {
  // One frame every 10 s: after the first, the source stalls past live_stall_timeout_s.
  SourceOptions options;
  options.live_stall_timeout_s = 0.3;
  options.reconnect_backoff_initial_s = 0.05;
  absl::StatusOr<std::unique_ptr<GstFrameSource>> source =
      GstFrameSource::Open("gst:videotestsrc is-live=true ! video/x-raw,width=64,height=48,framerate=1/10", options);
  ASSERT_TRUE(source.ok()) << source.status();
  EXPECT_TRUE((*source)->stats().live);
  EXPECT_EQ(PullFrames(**source, 1, 5.0, /*min_connection=*/1), 1);
  EXPECT_THAT((*source)->stats().last_error, HasSubstr("no frame for"));
}

TEST_F(GstSourceTest, ReconnectsStopAfterTheConfiguredAttempts) {
  auto server = std::make_unique<LoopbackRtspServer>(0);
  ASSERT_EQ(server->error(), "");
  SourceOptions options;
  options.reconnect_backoff_initial_s = 0.05;
  options.reconnect_backoff_max_s = 0.1;
  options.live_stall_timeout_s = 1.0;
  options.max_consecutive_reconnects = 2;
  const std::string uri = absl::StrCat("rtsp://127.0.0.1:", server->port(), "/test");
  absl::StatusOr<std::unique_ptr<GstFrameSource>> source = GstFrameSource::Open(uri, options);
  ASSERT_TRUE(source.ok()) << source.status();
  server.reset();  // and never back
  absl::Status final_status;
  const Clock::time_point start = Clock::now();
  while (final_status.ok() && SecondsSince(start) < 10.0) {
    absl::StatusOr<std::optional<CapturedFrame>> frame = (*source)->Next(0.25);
    if (!frame.ok() && !absl::IsDeadlineExceeded(frame.status())) final_status = frame.status();
  }
  EXPECT_EQ(final_status.code(), absl::StatusCode::kUnavailable) << final_status;
  EXPECT_THAT(final_status.message(), HasSubstr("gave up after 2 reconnect attempts"));
  EXPECT_THAT(final_status.message(), HasSubstr(uri));
  // Final: it stays failed.
  EXPECT_EQ((*source)->Next(0.01).status(), final_status);
}

TEST_F(GstSourceTest, UnreachableRtspServerIsAnErrorNamingTheUri) {
  // A port that was just free: bind one, read it, close it.
  int port = 0;
  {
    LoopbackRtspServer probe(0);
    port = probe.port();
  }
  SourceOptions options;
  options.first_frame_timeout_s = 8.0;
  const std::string uri = absl::StrCat("rtsp://127.0.0.1:", port, "/none");
  absl::StatusOr<std::unique_ptr<GstFrameSource>> source = GstFrameSource::Open(uri, options);
  ASSERT_FALSE(source.ok());
  std::cout << source.status() << "\n";
  EXPECT_THAT(source.status().message(), HasSubstr(uri));
}

TEST_F(GstSourceTest, MissingFileIsNotFoundNamingIt) {
  absl::StatusOr<std::unique_ptr<GstFrameSource>> source =
      GstFrameSource::Open("file:///nonexistent/marrt/clip.avi", SourceOptions{});
  ASSERT_FALSE(source.ok());
  EXPECT_EQ(source.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(source.status().message(), HasSubstr("file:///nonexistent/marrt/clip.avi"));
}

TEST_F(GstSourceTest, FileThatIsNoMediaIsAnErrorNamingIt) {
  const std::filesystem::path dir = MakeTempDir();
  const std::filesystem::path file = dir / "notes.avi";
  std::ofstream(file) << "this is not a video\n";
  const std::string uri = absl::StrCat("file://", file.string());
  absl::StatusOr<std::unique_ptr<GstFrameSource>> source = GstFrameSource::Open(uri, SourceOptions{});
  ASSERT_FALSE(source.ok());
  EXPECT_THAT(source.status().message(), HasSubstr(uri));
  std::cout << source.status() << "\n";
  std::filesystem::remove_all(dir);
}

TEST_F(GstSourceTest, UnknownSchemeIsRejected) {
  absl::StatusOr<std::unique_ptr<GstFrameSource>> source = GstFrameSource::Open("webcam:0", SourceOptions{});
  ASSERT_FALSE(source.ok());
  EXPECT_EQ(source.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(source.status().message(), HasSubstr("webcam:0"));
}

TEST_F(GstSourceTest, MissingCameraIsAnErrorNamingTheDevice) {
  absl::StatusOr<std::unique_ptr<GstFrameSource>> source = GstFrameSource::Open("v4l2:///dev/video99", SourceOptions{});
  ASSERT_FALSE(source.ok());
  EXPECT_THAT(source.status().message(), HasSubstr("/dev/video99"));
  std::cout << source.status() << "\n";
  EXPECT_THAT(source.status().code(), AnyOf(absl::StatusCode::kNotFound, absl::StatusCode::kUnavailable));
}

TEST_F(GstSourceTest, UnbuildablePipelineIsAnError) {
  absl::StatusOr<std::unique_ptr<GstFrameSource>> source =
      GstFrameSource::Open("gst:nosuchelement_marrt ! videoconvert", SourceOptions{});
  ASSERT_FALSE(source.ok());
  EXPECT_EQ(source.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(source.status().message(), HasSubstr("nosuchelement_marrt"));
}

TEST_F(GstSourceTest, FrameLargerThanTheMaximumIsRefused) {
  SourceOptions options;
  options.limits.max_width = 320;
  options.limits.max_height = 240;
  absl::StatusOr<std::unique_ptr<GstFrameSource>> source =
      GstFrameSource::Open("testsrc:width=640,height=480", options);
  ASSERT_FALSE(source.ok());
  EXPECT_EQ(source.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(source.status().message(), HasSubstr("640x480 exceeds the maximum 320x240"));
  EXPECT_THAT(source.status().message(), HasSubstr("testsrc:width=640,height=480"));
}

TEST_F(GstSourceTest, OptionsCheckNamesTheBadField) {
  SourceOptions options;
  options.reconnect_backoff_max_s = 0.1;  // below the initial 0.5
  EXPECT_EQ(ErrorField(options.Check()), "reconnect_backoff_max_s");
  options = SourceOptions{};
  options.first_frame_timeout_s = 0.0;
  EXPECT_EQ(ErrorField(options.Check()), "first_frame_timeout_s");
  EXPECT_FALSE(GstFrameSource::Open("testsrc:", options).ok());
}

}  // namespace
}  // namespace marrt
