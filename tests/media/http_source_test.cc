// Pins GstFrameSource on http:// URIs (media/gst_source.h, thesis 4.2.1 FraGra:
// uridecodebin → souphttpsrc, gstreamer1.0-plugins-good) against a real HTTP/1.1 server on
// loopback (tests/media/loopback_http_server.h) serving a clip encoded at test time: every frame
// arrives, in order, at its size; a 404 and a refused connection are errors naming the URI (and,
// for the refused connection, its cause). The server helper itself is pinned first over a plain
// socket (souphttpsrc reads this AVI front to back without Range requests, but a seeking reader
// would send them). Every wait is bounded.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <string>

#include "absl/strings/str_cat.h"
#include "media/gst_runtime.h"
#include "media/gst_source.h"
#include "tests/media/gst_test_media.h"
#include "tests/media/loopback_http_server.h"

namespace marrt {
namespace {

using ::testing::AnyOf;
using ::testing::HasSubstr;
using testing::LoopbackHttpServer;

class HttpSourceTest : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_TRUE(EnsureGstreamerInitialized().ok()); }
};

// The test clip's bytes (30 frames, 320x240, MJPEG in AVI), encoded once.
const std::string& ClipBytes() {
  static const std::string* bytes = [] {
    const std::filesystem::path dir = testing::MakeTempDir();
    const std::filesystem::path file = dir / "bars.avi";
    const std::string error = testing::EncodeTestClip(file, 30, 320, 240);
    EXPECT_EQ(error, "") << "cannot encode the test clip";
    std::ifstream in(file, std::ios::binary);
    auto* out = new std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::filesystem::remove_all(dir);
    return out;
  }();
  return *bytes;
}

// Reads a finite source to its end (at most 100 frames), checking each frame is a decoded
// 320x240 SMPTE frame at 30 frames/s; the frames read.
int ReadBars(GstFrameSource& source) {
  int frames = 0;
  while (frames < 100) {
    absl::StatusOr<std::optional<CapturedFrame>> frame = source.Next(5.0);
    EXPECT_TRUE(frame.ok()) << frame.status();
    if (!frame.ok() || !frame->has_value()) break;
    const cv::Mat& image = (*frame)->image;
    EXPECT_EQ(image.size(), cv::Size(320, 240));
    EXPECT_EQ(image.type(), CV_8UC3);
    if (image.size() != cv::Size(320, 240) || image.type() != CV_8UC3) break;
    EXPECT_EQ((*frame)->index, frames);
    EXPECT_NEAR((*frame)->timestamp_s, frames / 30.0, 1e-3);
    // SMPTE bars decoded, not garbage: the second of seven bars is yellow.
    const cv::Vec3b yellow = image.at<cv::Vec3b>(40, 3 * 320 / 14);
    EXPECT_LT(yellow[0], 40);
    EXPECT_GT(yellow[1], 160);
    EXPECT_GT(yellow[2], 160);
    ++frames;
  }
  return frames;
}

// Prints what the client asked for; the body bytes sent in all.
size_t LogRequests(const std::vector<testing::HttpRequestRecord>& requests) {
  size_t bytes = 0;
  for (const auto& r : requests) {
    bytes += r.body_bytes_sent;
    std::cout << "http: " << r.method << " " << r.target << " range '" << r.range << "' -> " << r.status << ", "
              << r.body_bytes_sent << " bytes\n";
  }
  return bytes;
}

// One raw HTTP/1.1 exchange with the server (bounded by socket timeouts): the whole response.
std::string RawRequest(int port, const std::string& request) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  timeval tv{5, 0};
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = htons(static_cast<uint16_t>(port));
  std::string response;
  if (connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0 &&
      send(fd, request.data(), request.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(request.size())) {
    char buffer[4096];
    ssize_t n = 0;
    while ((n = recv(fd, buffer, sizeof(buffer), 0)) > 0) response.append(buffer, static_cast<size_t>(n));
  }
  close(fd);
  return response;
}

TEST_F(HttpSourceTest, LoopbackServerAnswersRangesAndUnknownPaths) {
  auto server = LoopbackHttpServer::Start("0123456789abcdefghij");
  ASSERT_TRUE(server.ok()) << server.status();
  const int port = (*server)->port();
  const std::string whole = RawRequest(port, "GET /clip.avi HTTP/1.1\r\nHost: x\r\n\r\n");
  EXPECT_THAT(whole, HasSubstr("HTTP/1.1 200 OK\r\n"));
  EXPECT_THAT(whole, HasSubstr("Content-Length: 20\r\n"));
  EXPECT_THAT(whole, HasSubstr("Accept-Ranges: bytes\r\n"));
  EXPECT_EQ(whole.substr(whole.size() - 20), "0123456789abcdefghij");

  const std::string middle = RawRequest(port, "GET /clip.avi HTTP/1.1\r\nHost: x\r\nRange: bytes=5-9\r\n\r\n");
  EXPECT_THAT(middle, HasSubstr("HTTP/1.1 206 Partial Content\r\n"));
  EXPECT_THAT(middle, HasSubstr("Content-Range: bytes 5-9/20\r\n"));
  EXPECT_EQ(middle.substr(middle.size() - 5), "56789");
  const std::string tail = RawRequest(port, "GET /clip.avi HTTP/1.1\r\nHost: x\r\nrange: bytes=-3\r\n\r\n");
  EXPECT_EQ(tail.substr(tail.size() - 3), "hij");
  const std::string open_end = RawRequest(port, "GET /clip.avi HTTP/1.1\r\nHost: x\r\nRange: bytes=17-\r\n\r\n");
  EXPECT_THAT(open_end, HasSubstr("Content-Range: bytes 17-19/20\r\n"));
  EXPECT_THAT(RawRequest(port, "GET /clip.avi HTTP/1.1\r\nRange: bytes=20-\r\n\r\n"), HasSubstr("416"));
  const std::string head = RawRequest(port, "HEAD /clip.avi HTTP/1.1\r\n\r\n");
  EXPECT_THAT(head, HasSubstr("Content-Length: 20\r\n"));
  EXPECT_EQ(head.substr(head.size() - 4), "\r\n\r\n") << "HEAD has no body";
  EXPECT_THAT(RawRequest(port, "GET /other HTTP/1.1\r\n\r\n"), HasSubstr("HTTP/1.1 404 Not Found\r\n"));
  EXPECT_EQ((*server)->requests().size(), 7u);
}

TEST_F(HttpSourceTest, ServedClipIsReadFrameByFrameThenEnds) {
  ASSERT_FALSE(ClipBytes().empty());
  auto server = LoopbackHttpServer::Start(ClipBytes());
  ASSERT_TRUE(server.ok()) << server.status();
  SourceOptions options;
  options.target = DecodeTarget::kBgr;
  absl::StatusOr<std::unique_ptr<GstFrameSource>> source = GstFrameSource::Open((*server)->Url(), options);
  ASSERT_TRUE(source.ok()) << source.status();
  EXPECT_FALSE((*source)->stats().live) << "an http:// file is finite: no frame may be dropped";
  EXPECT_EQ(ReadBars(**source), 30);
  absl::StatusOr<std::optional<CapturedFrame>> after = (*source)->Next(1.0);
  ASSERT_TRUE(after.ok());
  EXPECT_FALSE(after->has_value());
  source->reset();
  (*server)->Stop();
  const auto requests = (*server)->requests();
  ASSERT_FALSE(requests.empty());
  for (const auto& r : requests) {
    EXPECT_EQ(r.target, "/clip.avi");
    EXPECT_THAT(r.status, AnyOf(200, 206));
  }
  EXPECT_GE(LogRequests(requests), ClipBytes().size()) << "the whole clip was read";
}

TEST_F(HttpSourceTest, NotFoundIsAnErrorNamingTheUri) {
  auto server = LoopbackHttpServer::Start(ClipBytes());
  ASSERT_TRUE(server.ok()) << server.status();
  const std::string uri = (*server)->Url("/missing.avi");
  SourceOptions options;
  options.first_frame_timeout_s = 8.0;
  absl::StatusOr<std::unique_ptr<GstFrameSource>> source = GstFrameSource::Open(uri, options);
  ASSERT_FALSE(source.ok());
  std::cout << source.status() << "\n";
  EXPECT_EQ(source.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(source.status().message(), HasSubstr(uri));
  EXPECT_THAT(source.status().message(), HasSubstr("Not Found"));
  ASSERT_FALSE((*server)->requests().empty());
  EXPECT_EQ((*server)->requests()[0].status, 404);
}

TEST_F(HttpSourceTest, RefusedConnectionIsAnErrorNamingTheUri) {
  // A port that was just free: bind it, read it, close it; nothing listens there.
  int port = 0;
  {
    auto probe = LoopbackHttpServer::Start("");
    ASSERT_TRUE(probe.ok()) << probe.status();
    port = (*probe)->port();
  }
  const std::string uri = absl::StrCat("http://127.0.0.1:", port, "/clip.avi");
  SourceOptions options;
  options.first_frame_timeout_s = 8.0;
  absl::StatusOr<std::unique_ptr<GstFrameSource>> source = GstFrameSource::Open(uri, options);
  ASSERT_FALSE(source.ok());
  std::cout << source.status() << "\n";
  EXPECT_EQ(source.status().code(), absl::StatusCode::kUnavailable);
  EXPECT_THAT(source.status().message(), HasSubstr(uri));
}

}  // namespace
}  // namespace marrt
