// The service's edge over real gRPC on loopback (port 0): TLS and mutual TLS with throwaway
// certificates made by openssl in a temp dir, bearer tokens, health per service name, the idle
// timeout, per-session limits (cameras, frame rate, open size, models, calibrations), unknown
// enum values refused, no exception escaping a reactor, error texts that name their field once,
// and Ingest closed by default (schemes, a file root, a gst element allow-list).
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <thread>

#include <gmock/gmock.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "absl/strings/str_cat.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "marrt/v1/marrt.grpc.pb.h"
#include "server/service/grpc_server.h"
#include "server/service/marrt_service.h"
#include "server/service/metrics_exporter.h"
#include "tests/support/test_certificates.h"

namespace marrt {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;

fs::path TempDir(const std::string& name) {
  fs::path dir = fs::path(::testing::TempDir()) / (name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// A textured grey frame (what the edge tests send; tracking quality is not their subject).
v1::TrackRequest NoiseFrame(double t, int seed) {
  cv::Mat gray(240, 320, CV_8UC1);
  cv::theRNG().state = static_cast<uint64_t>(seed) + 1;
  cv::randu(gray, 0, 255);
  v1::TrackRequest r;
  r.mutable_frame()->set_timestamp_s(t);
  v1::RawImage* raw = r.mutable_frame()->mutable_raw();
  raw->set_format(v1::PIXEL_FORMAT_GRAY8);
  raw->set_width(gray.cols);
  raw->set_height(gray.rows);
  raw->set_data(gray.data, gray.total());
  return r;
}

v1::SessionOpen SmallOpen() {
  v1::SessionOpen open;
  v1::CameraModel* m = open.mutable_camera();
  m->set_width(320);
  m->set_height(240);
  m->set_fx(277);
  m->set_fy(277);
  m->set_cx(160);
  m->set_cy(120);
  return open;
}

v1::TrackRequest OpenRequest(const v1::SessionOpen& open) {
  v1::TrackRequest r;
  *r.mutable_open() = open;
  return r;
}

class EdgeTest : public ::testing::Test {
 protected:
  void Start(ServiceOptions options = {}, GrpcServerOptions grpc_options = {}) {
    grpc_options.listen = "127.0.0.1:0";
    service_ = std::make_unique<MarrtService>(options);
    absl::StatusOr<RunningServer> running = StartGrpcServer(grpc_options, service_.get());
    ASSERT_TRUE(running.ok()) << running.status();
    server_ = std::move(running->server);
    address_ = running->address;
  }
  void TearDown() override {
    if (server_) {
      service_->BeginShutdown();
      server_->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(5));
      server_->Wait();
    }
  }

  std::shared_ptr<grpc::Channel> Plaintext() {
    return grpc::CreateChannel(address_, grpc::InsecureChannelCredentials());
  }
  std::shared_ptr<grpc::Channel> Tls(const std::string& ca, const std::string& cert = "", const std::string& key = "") {
    const testing::TestCertificates& c = testing::TestCertificates::Get();
    grpc::SslCredentialsOptions ssl;
    ssl.pem_root_certs = c.Pem(ca);
    if (!cert.empty()) {
      ssl.pem_cert_chain = c.Pem(cert);
      ssl.pem_private_key = c.Pem(key);
    }
    return grpc::CreateChannel(address_, grpc::SslCredentials(ssl));
  }

  // Health of `service` through `channel`; the status of the call when it fails.
  grpc::Status Health(const std::shared_ptr<grpc::Channel>& channel, const std::string& service,
                      grpc::health::v1::HealthCheckResponse* response) {
    auto stub = grpc::health::v1::Health::NewStub(channel);
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
    grpc::health::v1::HealthCheckRequest request;
    request.set_service(service);
    return stub->Check(&ctx, request, response);
  }

  // Opens a session and sends `frames` frames in lockstep; the final status, frame responses in
  // `responses`.
  grpc::Status Stream(const std::shared_ptr<grpc::Channel>& channel, const v1::SessionOpen& open, int frames,
                      std::vector<v1::TrackResponse>* responses = nullptr, const std::string& token = "") {
    auto stub = v1::MarrtService::NewStub(channel);
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
    if (!token.empty()) ctx.AddMetadata("authorization", "Bearer " + token);
    auto stream = stub->Track(&ctx);
    v1::TrackResponse r;
    if (stream->Write(OpenRequest(open)) && stream->Read(&r) && r.has_started()) {
      for (int i = 0; i < frames; ++i) {
        if (!stream->Write(NoiseFrame(i / 30.0, i)) || !stream->Read(&r)) break;
        if (responses) responses->push_back(r);
      }
    }
    stream->WritesDone();
    while (stream->Read(&r)) {
    }
    return stream->Finish();
  }

  std::unique_ptr<MarrtService> service_;
  std::unique_ptr<grpc::Server> server_;
  std::string address_;
};

// ---------------------------------------------------------------------------------------------
// TLS

TEST_F(EdgeTest, TlsServerServesTlsClientsAndRefusesPlaintext) {
  const testing::TestCertificates& c = testing::TestCertificates::Get();
  ASSERT_TRUE(c.ok()) << "openssl failed; see " << c.Path("openssl.log");
  GrpcServerOptions tls;
  tls.tls_cert_file = c.Path("server.pem");
  tls.tls_key_file = c.Path("server.key");
  Start({}, tls);

  grpc::health::v1::HealthCheckResponse health;
  const grpc::Status plain = Health(Plaintext(), "", &health);
  EXPECT_EQ(plain.error_code(), grpc::StatusCode::UNAVAILABLE) << plain.error_message();

  std::vector<v1::TrackResponse> responses;
  const grpc::Status tls_status = Stream(Tls("ca.pem"), SmallOpen(), 3, &responses);
  EXPECT_TRUE(tls_status.ok()) << tls_status.error_message();
  EXPECT_EQ(responses.size(), 3u);

  // A client that trusts another CA does not accept the server.
  EXPECT_EQ(Health(Tls("other_ca.pem"), "", &health).error_code(), grpc::StatusCode::UNAVAILABLE);
}

TEST_F(EdgeTest, MutualTlsRequiresAClientCertificateFromItsCa) {
  const testing::TestCertificates& c = testing::TestCertificates::Get();
  ASSERT_TRUE(c.ok()) << "openssl failed; see " << c.Path("openssl.log");
  GrpcServerOptions tls;
  tls.tls_cert_file = c.Path("server.pem");
  tls.tls_key_file = c.Path("server.key");
  tls.tls_client_ca_file = c.Path("ca.pem");
  Start({}, tls);

  grpc::health::v1::HealthCheckResponse health;
  EXPECT_EQ(Health(Tls("ca.pem"), "", &health).error_code(), grpc::StatusCode::UNAVAILABLE) << "no client certificate";
  EXPECT_EQ(Health(Tls("ca.pem", "other.pem", "other.key"), "", &health).error_code(), grpc::StatusCode::UNAVAILABLE)
      << "a client certificate from another CA";
  const grpc::Status ok = Health(Tls("ca.pem", "client.pem", "client.key"), "", &health);
  EXPECT_TRUE(ok.ok()) << ok.error_message();
  EXPECT_EQ(health.status(), grpc::health::v1::HealthCheckResponse::SERVING);
}

TEST_F(EdgeTest, ServerOptionsNameWhatIsWrong) {
  GrpcServerOptions half;
  half.tls_cert_file = "server.pem";
  EXPECT_THAT(std::string(half.Check().message()), HasSubstr("--tls-key"));
  GrpcServerOptions missing;
  missing.listen = "127.0.0.1:0";
  missing.tls_cert_file = "/nonexistent/server.pem";
  missing.tls_key_file = "/nonexistent/server.key";
  MarrtService service({});
  const absl::StatusOr<RunningServer> running = StartGrpcServer(missing, &service);
  ASSERT_FALSE(running.ok());
  EXPECT_THAT(std::string(running.status().message()), HasSubstr("--tls-cert: cannot read '/nonexistent/server.pem'"));
}

// ---------------------------------------------------------------------------------------------
// Tokens

TEST_F(EdgeTest, TokensAreRequiredForEveryRpcButHealth) {
  absl::StatusOr<TokenTable> tokens =
      TokenTable::Parse("# test tokens\nalpha-0123456789abcdef alice\nbravo-0123456789abcdef\n", "tokens.txt");
  ASSERT_TRUE(tokens.ok()) << tokens.status();
  ServiceOptions options;
  options.tokens = std::make_shared<const TokenTable>(*tokens);
  Start(options);

  grpc::health::v1::HealthCheckResponse health;
  EXPECT_TRUE(Health(Plaintext(), "", &health).ok()) << "probes need no token";

  const grpc::Status missing = Stream(Plaintext(), SmallOpen(), 1);
  EXPECT_EQ(missing.error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_THAT(missing.error_message(), HasSubstr("no `authorization: Bearer <token>`"));

  const grpc::Status wrong = Stream(Plaintext(), SmallOpen(), 1, nullptr, "alpha-0123456789abcdeX");
  EXPECT_EQ(wrong.error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_THAT(wrong.error_message(), HasSubstr("not valid"));

  std::vector<v1::TrackResponse> responses;
  const grpc::Status right = Stream(Plaintext(), SmallOpen(), 2, &responses, "bravo-0123456789abcdef");
  EXPECT_TRUE(right.ok()) << right.error_message();
  EXPECT_EQ(responses.size(), 2u);

  // Ingest and Calibrate are guarded the same way.
  auto stub = v1::MarrtService::NewStub(Plaintext());
  grpc::ClientContext ingest_ctx;
  v1::IngestRequest ingest;
  ingest.set_source("rtsp://127.0.0.1:1/none");
  auto reader = stub->Ingest(&ingest_ctx, ingest);
  v1::TrackResponse r;
  while (reader->Read(&r)) {
  }
  EXPECT_EQ(reader->Finish().error_code(), grpc::StatusCode::UNAUTHENTICATED);
  grpc::ClientContext calibrate_ctx;
  v1::CalibrateResponse result;
  auto writer = stub->Calibrate(&calibrate_ctx, &result);
  writer->WritesDone();
  EXPECT_EQ(writer->Finish().error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(service_->metrics().streams_unauthenticated.load(), 4);
}

TEST(TokenTableTest, ParsingNamesTheLine) {
  EXPECT_THAT(std::string(TokenTable::Parse("short\n", "t.txt").status().message()), HasSubstr("t.txt:1"));
  EXPECT_THAT(std::string(TokenTable::Parse("\n\naaaaaaaaaaaaaaaa x y\n", "t.txt").status().message()),
              HasSubstr("t.txt:3"));
  EXPECT_THAT(std::string(TokenTable::Parse("aaaaaaaaaaaaaaaa\naaaaaaaaaaaaaaaa\n", "t").status().message()),
              HasSubstr("twice"));
  EXPECT_FALSE(TokenTable::Parse("# nothing\n", "t").ok());
  const absl::StatusOr<TokenTable> table = TokenTable::Parse("aaaaaaaaaaaaaaaa ops\n", "t");
  ASSERT_TRUE(table.ok());
  EXPECT_EQ(*table->Authenticate("Bearer aaaaaaaaaaaaaaaa"), "ops");
  EXPECT_EQ(*table->Authenticate("bearer   aaaaaaaaaaaaaaaa "), "ops");
  EXPECT_FALSE(table->Authenticate("Basic aaaaaaaaaaaaaaaa").ok());
  EXPECT_FALSE(table->Authenticate("Bearer aaaaaaaaaaaaaaa").ok());
  EXPECT_FALSE(table->Authenticate(std::nullopt).ok());
}

// ---------------------------------------------------------------------------------------------
// Health, idle streams, vanished clients

TEST_F(EdgeTest, HealthAnswersForTheServiceName) {
  Start();
  grpc::health::v1::HealthCheckResponse health;
  ASSERT_TRUE(Health(Plaintext(), "marrt.v1.MarrtService", &health).ok());
  EXPECT_EQ(health.status(), grpc::health::v1::HealthCheckResponse::SERVING);
  SetServing(server_.get(), false);
  ASSERT_TRUE(Health(Plaintext(), "marrt.v1.MarrtService", &health).ok());
  EXPECT_EQ(health.status(), grpc::health::v1::HealthCheckResponse::NOT_SERVING);
}

TEST_F(EdgeTest, AnIdleStreamEndsAndFreesItsSlot) {
  ServiceOptions options;
  options.max_sessions = 1;
  options.idle_timeout_s = 1.0;
  Start(options);
  auto stub = v1::MarrtService::NewStub(Plaintext());
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
  auto silent = stub->Track(&ctx);
  ASSERT_TRUE(silent->Write(OpenRequest(SmallOpen())));
  v1::TrackResponse r;
  ASSERT_TRUE(silent->Read(&r));
  ASSERT_TRUE(r.has_started());
  // The slot is held: a second session is refused.
  EXPECT_EQ(Stream(Plaintext(), SmallOpen(), 0).error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  // Then the silent one is ended by the server...
  const auto start = std::chrono::steady_clock::now();
  while (silent->Read(&r)) {
  }
  const grpc::Status ended = silent->Finish();
  const double waited_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(ended.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED);
  EXPECT_THAT(ended.error_message(), HasSubstr("--idle-timeout-s"));
  EXPECT_LT(waited_s, 5.0);
  // ... and a new session is admitted.
  EXPECT_TRUE(Stream(Plaintext(), SmallOpen(), 1).ok());
  EXPECT_EQ(service_->metrics().streams_idle_ended.load(), 1);
}

// ---------------------------------------------------------------------------------------------
// Limits

// A loopback TCP relay that can go silent: it stops passing bytes either way but keeps both
// connections open, as a client whose network vanished looks to the server.
class SilentRelay {
 public:
  explicit SilentRelay(int server_port) : server_port_(server_port) {
    listen_fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t len = sizeof(addr);
    if (::bind(listen_fd_, reinterpret_cast<sockaddr*>(&addr), len) != 0 || ::listen(listen_fd_, 4) != 0 ||
        ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&addr), &len) != 0) {
      return;
    }
    port_ = ntohs(addr.sin_port);
    thread_ = std::thread([this] { Run(); });
  }
  ~SilentRelay() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    for (int fd : {listen_fd_, client_fd_, upstream_fd_}) {
      if (fd >= 0) ::close(fd);
    }
  }
  int port() const { return port_; }
  void GoSilent() { silent_ = true; }

 private:
  void Run() {
    pollfd accept_poll{listen_fd_, POLLIN, 0};
    while (!stop_ && ::poll(&accept_poll, 1, 50) <= 0) {
    }
    if (stop_) return;
    client_fd_ = ::accept(listen_fd_, nullptr, nullptr);
    upstream_fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<uint16_t>(server_port_));
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (client_fd_ < 0 || ::connect(upstream_fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) return;
    char buf[16384];
    while (!stop_) {
      if (silent_) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
        continue;
      }
      pollfd fds[2] = {{client_fd_, POLLIN, 0}, {upstream_fd_, POLLIN, 0}};
      if (::poll(fds, 2, 20) <= 0) continue;
      for (int i = 0; i < 2; ++i) {
        if (!(fds[i].revents & (POLLIN | POLLHUP))) continue;
        const ssize_t n = ::recv(fds[i].fd, buf, sizeof(buf), 0);
        if (n <= 0) return;
        if (::send(fds[1 - i].fd, buf, static_cast<size_t>(n), MSG_NOSIGNAL) != n) return;
      }
    }
  }

  const int server_port_;
  int listen_fd_ = -1, client_fd_ = -1, upstream_fd_ = -1;
  int port_ = 0;
  std::atomic<bool> stop_{false}, silent_{false};
  std::thread thread_;
};

TEST_F(EdgeTest, AClientWhoseNetworkVanishedFreesItsSlotWithinTheKeepalive) {
  ServiceOptions options;
  options.max_sessions = 1;
  options.idle_timeout_s = 0.0;  // only keepalive may notice
  GrpcServerOptions grpc_options;
  grpc_options.keepalive_time_s = 1.0;
  grpc_options.keepalive_timeout_s = 1.0;
  Start(options, grpc_options);
  const int server_port = std::stoi(address_.substr(address_.rfind(':') + 1));
  SilentRelay relay(server_port);
  ASSERT_GT(relay.port(), 0);

  auto stub = v1::MarrtService::NewStub(
      grpc::CreateChannel("127.0.0.1:" + std::to_string(relay.port()), grpc::InsecureChannelCredentials()));
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
  auto stream = stub->Track(&ctx);
  ASSERT_TRUE(stream->Write(OpenRequest(SmallOpen())));
  v1::TrackResponse r;
  ASSERT_TRUE(stream->Read(&r));
  ASSERT_TRUE(r.has_started());
  EXPECT_EQ(Stream(Plaintext(), SmallOpen(), 0).error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);

  relay.GoSilent();
  const auto start = std::chrono::steady_clock::now();
  grpc::Status next;
  double waited_s = 0.0;
  while (waited_s < 15.0) {
    next = Stream(Plaintext(), SmallOpen(), 1);
    if (next.ok()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    waited_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  EXPECT_TRUE(next.ok()) << "the slot was not freed within " << waited_s << " s: " << next.error_message();
  EXPECT_LT(waited_s, 6.0) << "keepalive 1 s + 1 s";
  ctx.TryCancel();
}

TEST_F(EdgeTest, AClientThatStopsReadingIsCancelledAndFreesItsSlot) {
  ServiceOptions options;
  options.max_sessions = 1;
  options.idle_timeout_s = 1.0;
  Start(options);
  // A small receive window, so that unread responses stop the server's writes soon.
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_HTTP2_BDP_PROBE, 0);
  args.SetInt(GRPC_ARG_HTTP2_STREAM_LOOKAHEAD_BYTES, 16 << 10);
  auto stub = v1::MarrtService::NewStub(grpc::CreateCustomChannel(address_, grpc::InsecureChannelCredentials(), args));
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
  auto stream = stub->Track(&ctx);
  v1::SessionOpen open = SmallOpen();
  open.mutable_outputs()->set_features(true);  // large responses
  ASSERT_TRUE(stream->Write(OpenRequest(open)));
  v1::TrackResponse r;
  ASSERT_TRUE(stream->Read(&r));
  ASSERT_TRUE(r.has_started());
  // Frames keep coming (so the stream is not idle), their answers are never read.
  const auto start = std::chrono::steady_clock::now();
  grpc::Status next;
  double waited_s = 0.0;
  for (int i = 0; waited_s < 15.0; ++i) {
    if (!stream->Write(NoiseFrame(i / 30.0, i))) break;  // the server cancelled the stream
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    waited_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  EXPECT_LT(waited_s, 10.0) << "the server kept writing to a client that does not read";
  for (waited_s = 0.0; waited_s < 10.0;) {
    next = Stream(Plaintext(), SmallOpen(), 1);
    if (next.ok()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    waited_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  EXPECT_TRUE(next.ok()) << "the slot was not freed: " << next.error_message();
  while (stream->Read(&r)) {
  }
  EXPECT_EQ(stream->Finish().error_code(), grpc::StatusCode::CANCELLED);
  EXPECT_GE(service_->metrics().streams_idle_ended.load(), 1);
}

TEST_F(EdgeTest, AnIdleCalibrationEndsAndFreesItsSlot) {
  ServiceOptions options;
  options.max_calibrations = 1;
  options.idle_timeout_s = 1.0;
  Start(options);
  auto stub = v1::MarrtService::NewStub(Plaintext());
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
  v1::CalibrateResponse result;
  auto writer = stub->Calibrate(&ctx, &result);
  v1::CalibrateRequest config;
  config.mutable_config()->set_columns(9);
  config.mutable_config()->set_rows(6);
  config.mutable_config()->set_square_size_m(0.025);
  ASSERT_TRUE(writer->Write(config));
  // Silent from here: the server ends the stream.
  const grpc::Status ended = writer->Finish();
  EXPECT_EQ(ended.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED) << ended.error_message();
  EXPECT_THAT(ended.error_message(), HasSubstr("--idle-timeout-s"));
}

TEST_F(EdgeTest, ASessionBelongsToThePrincipalThatCreatedIt) {
  absl::StatusOr<TokenTable> tokens =
      TokenTable::Parse("alice-0123456789abcdef alice\nbob-0123456789abcdefgh bob\n", "tokens.txt");
  ASSERT_TRUE(tokens.ok()) << tokens.status();
  ServiceOptions options;
  options.tokens = std::make_shared<const TokenTable>(*tokens);
  Start(options);
  auto stub = v1::MarrtService::NewStub(Plaintext());
  grpc::ClientContext alice_ctx;
  alice_ctx.AddMetadata("authorization", "Bearer alice-0123456789abcdef");
  auto alice = stub->Track(&alice_ctx);
  v1::SessionOpen open = SmallOpen();
  open.set_session_id("shared");
  ASSERT_TRUE(alice->Write(OpenRequest(open)));
  v1::TrackResponse r;
  ASSERT_TRUE(alice->Read(&r));
  ASSERT_TRUE(r.has_started());
  open.set_camera_id("cam1");
  const grpc::Status bob = Stream(Plaintext(), open, 0, nullptr, "bob-0123456789abcdefgh");
  EXPECT_EQ(bob.error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_THAT(bob.error_message(), HasSubstr("belongs to another principal"));
  const grpc::Status alice_again = Stream(Plaintext(), open, 0, nullptr, "alice-0123456789abcdef");
  EXPECT_TRUE(alice_again.ok()) << alice_again.error_message();
  alice->WritesDone();
  while (alice->Read(&r)) {
  }
  EXPECT_TRUE(alice->Finish().ok());
}

TEST_F(EdgeTest, CamerasPerSessionAreLimited) {
  ServiceOptions options;
  options.max_cameras_per_session = 2;
  Start(options);
  auto stub = v1::MarrtService::NewStub(Plaintext());
  std::vector<std::unique_ptr<grpc::ClientContext>> contexts;
  std::vector<std::unique_ptr<grpc::ClientReaderWriter<v1::TrackRequest, v1::TrackResponse>>> cameras;
  for (const char* id : {"cam0", "cam1"}) {
    v1::SessionOpen open = SmallOpen();
    open.set_session_id("shared");
    open.set_camera_id(id);
    contexts.push_back(std::make_unique<grpc::ClientContext>());
    cameras.push_back(stub->Track(contexts.back().get()));
    ASSERT_TRUE(cameras.back()->Write(OpenRequest(open)));
    v1::TrackResponse r;
    ASSERT_TRUE(cameras.back()->Read(&r));
    ASSERT_TRUE(r.has_started()) << id;
  }
  v1::SessionOpen third = SmallOpen();
  third.set_session_id("shared");
  third.set_camera_id("cam2");
  const grpc::Status refused = Stream(Plaintext(), third, 0);
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_THAT(refused.error_message(), HasSubstr("--max-cameras-per-session"));
  for (auto& camera : cameras) {
    camera->WritesDone();
    v1::TrackResponse r;
    while (camera->Read(&r)) {
    }
    EXPECT_TRUE(camera->Finish().ok());
  }
}

TEST_F(EdgeTest, FramesBeyondTheRateLimitAreDropped) {
  ServiceOptions options;
  options.max_fps_per_session = 4.0;  // a burst of 4, then 4 a second
  Start(options);
  auto stub = v1::MarrtService::NewStub(Plaintext());
  grpc::ClientContext ctx;
  auto stream = stub->Track(&ctx);
  ASSERT_TRUE(stream->Write(OpenRequest(SmallOpen())));
  const int sent = 12;
  for (int i = 0; i < sent; ++i) ASSERT_TRUE(stream->Write(NoiseFrame(i / 30.0, i)));
  stream->WritesDone();
  v1::TrackResponse r;
  int answered = 0, rate_limited = 0;
  while (stream->Read(&r)) {
    if (r.has_started()) continue;
    ++answered;
    if (r.drop_reason() == v1::DROP_REASON_RATE_LIMITED) {
      ++rate_limited;
      EXPECT_EQ(r.state(), v1::TRACKING_STATE_DROPPED);
      EXPECT_THAT(r.note(), HasSubstr("--max-fps-per-session"));
    }
  }
  EXPECT_TRUE(stream->Finish().ok());
  EXPECT_EQ(answered, sent) << "every frame is answered";
  EXPECT_GE(rate_limited, sent - 4 - 2);  // at most the burst and what refilled while sending
  EXPECT_EQ(service_->metrics().frames_rate_limited.load(), rate_limited);
}

TEST_F(EdgeTest, AFrameAboveTheByteLimitIsRejectedAndTheStreamGoesOn) {
  ServiceOptions options;
  options.limits.max_frame_bytes = 50000;  // below a 320x240 GRAY8 frame's 76800 bytes
  Start(options);
  auto stub = v1::MarrtService::NewStub(Plaintext());
  grpc::ClientContext ctx;
  auto stream = stub->Track(&ctx);
  ASSERT_TRUE(stream->Write(OpenRequest(SmallOpen())));
  ASSERT_TRUE(stream->Write(NoiseFrame(0.0, 1)));
  std::vector<uchar> jpeg;
  cv::Mat gray(240, 320, CV_8UC1, cv::Scalar(90));
  cv::imencode(".jpg", gray, jpeg);
  v1::TrackRequest small;
  small.mutable_frame()->set_timestamp_s(0.1);
  small.mutable_frame()->mutable_encoded()->set_encoding(v1::IMAGE_ENCODING_JPEG);
  small.mutable_frame()->mutable_encoded()->set_data(jpeg.data(), jpeg.size());
  ASSERT_TRUE(stream->Write(small));
  stream->WritesDone();
  std::vector<v1::TrackResponse> frames;
  v1::TrackResponse r;
  while (stream->Read(&r)) {
    if (!r.has_started()) frames.push_back(r);
  }
  EXPECT_TRUE(stream->Finish().ok());
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].state(), v1::TRACKING_STATE_REJECTED);
  EXPECT_EQ(frames[0].error().code(), v1::ERROR_CODE_RESOURCE_EXHAUSTED);
  EXPECT_EQ(frames[0].error().field(), "frame.raw.data");
  EXPECT_THAT(frames[0].error().message(), HasSubstr("--max-frame-mb"));
  EXPECT_NE(frames[1].state(), v1::TRACKING_STATE_REJECTED) << frames[1].error().message();
}

// Resident memory of this process, MiB.
double ResidentMib() {
  std::ifstream statm("/proc/self/statm");
  long pages = 0, resident = 0;
  statm >> pages >> resident;
  return static_cast<double>(resident) * static_cast<double>(sysconf(_SC_PAGESIZE)) / (1 << 20);
}

TEST_F(EdgeTest, AnOpenAboveTheSizeLimitsIsRefusedBeforeAnyAllocation) {
  Start();
  const double before_mib = ResidentMib();
  v1::SessionOpen huge = SmallOpen();
  huge.mutable_camera()->set_width(16384);
  huge.mutable_camera()->set_height(16384);
  huge.mutable_camera()->set_cx(8192);
  huge.mutable_camera()->set_cy(8192);
  for (double k : {-0.2, 0.05, 0.0, 0.0}) huge.mutable_camera()->add_distortion(k);
  huge.mutable_options()->mutable_preprocess()->set_undistort_frames(true);
  const grpc::Status refused = Stream(Plaintext(), huge, 0);
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_THAT(refused.error_message(), HasSubstr("open.camera.width"));
  EXPECT_THAT(refused.error_message(), HasSubstr("--max-width"));
  EXPECT_LT(ResidentMib() - before_mib, 64.0);

  v1::SessionOpen models = SmallOpen();
  for (int i = 0; i < 17; ++i) {
    v1::VirtualModel* m = models.add_models();
    m->set_model_id(absl::StrCat("m", i));
    m->set_primitive(v1::PRIMITIVE_CUBE);
  }
  const grpc::Status too_many = Stream(Plaintext(), models, 0);
  EXPECT_EQ(too_many.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_THAT(too_many.error_message(), HasSubstr("--max-models"));
}

TEST_F(EdgeTest, AnExceptionInsideAnOpenIsAnsweredAndFreesTheSlot) {
  // Limits raised so far that the undistortion maps of a 100000 x 100000 camera (80 GB) are
  // attempted: the allocation throws inside the open, on a gRPC thread.
  ServiceOptions options;
  options.max_sessions = 1;
  options.limits.image.max_width = 100000;
  options.limits.image.max_height = 100000;
  Start(options);
  v1::SessionOpen huge = SmallOpen();
  huge.mutable_camera()->set_width(100000);
  huge.mutable_camera()->set_height(100000);
  huge.mutable_camera()->set_cx(50000);
  huge.mutable_camera()->set_cy(50000);
  for (double k : {-0.2, 0.05, 0.0, 0.0}) huge.mutable_camera()->add_distortion(k);
  huge.mutable_options()->mutable_preprocess()->set_undistort_frames(true);
  const grpc::Status failed = Stream(Plaintext(), huge, 0);
  EXPECT_EQ(failed.error_code(), grpc::StatusCode::INTERNAL) << failed.error_message();
  EXPECT_THAT(failed.error_message(), HasSubstr("open: internal error"));
  // The one slot is free again, and shutdown (TearDown) is not blocked.
  EXPECT_TRUE(Stream(Plaintext(), SmallOpen(), 1).ok());
}

TEST_F(EdgeTest, CalibrationsAtOnceAreLimited) {
  ServiceOptions options;
  options.max_calibrations = 1;
  Start(options);
  auto stub = v1::MarrtService::NewStub(Plaintext());
  grpc::ClientContext first_ctx;
  v1::CalibrateResponse first_result;
  auto first = stub->Calibrate(&first_ctx, &first_result);
  v1::CalibrateRequest config;
  config.mutable_config()->set_columns(9);
  config.mutable_config()->set_rows(6);
  config.mutable_config()->set_square_size_m(0.025);
  ASSERT_TRUE(first->Write(config));
  // The server has the first stream once its config was read; the second is refused.
  grpc::Status second_status;
  for (int attempt = 0; attempt < 50; ++attempt) {
    grpc::ClientContext ctx;
    v1::CalibrateResponse result;
    auto second = stub->Calibrate(&ctx, &result);
    second->WritesDone();
    second_status = second->Finish();
    if (second_status.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED) break;
  }
  EXPECT_EQ(second_status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_THAT(second_status.error_message(), HasSubstr("--max-calibrations"));
  first->WritesDone();
  EXPECT_FALSE(first->Finish().ok());  // no views: the calibration itself fails, with a reason
}

// ---------------------------------------------------------------------------------------------
// Enums, error texts

TEST_F(EdgeTest, UnknownEnumValuesAreRefusedNamingTheField) {
  Start();
  v1::SessionOpen join = SmallOpen();
  join.set_join_mode(static_cast<v1::JoinMode>(42));
  grpc::Status st = Stream(Plaintext(), join, 0);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(st.error_message(), HasSubstr("open.join_mode"));

  v1::SessionOpen distortion = SmallOpen();
  distortion.mutable_camera()->set_distortion_model(static_cast<v1::DistortionModel>(9));
  st = Stream(Plaintext(), distortion, 0);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(st.error_message(), HasSubstr("open.camera.distortion_model"));

  auto stub = v1::MarrtService::NewStub(Plaintext());
  grpc::ClientContext ctx;
  v1::CalibrateResponse result;
  auto writer = stub->Calibrate(&ctx, &result);
  v1::CalibrateRequest config;
  config.mutable_config()->set_board(static_cast<v1::BoardType>(7));
  config.mutable_config()->set_columns(9);
  config.mutable_config()->set_rows(6);
  config.mutable_config()->set_square_size_m(0.025);
  writer->Write(config);
  writer->WritesDone();
  st = writer->Finish();
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(st.error_message(), HasSubstr("config.board"));
}

TEST_F(EdgeTest, IdsAreNamesWithoutSpaces) {
  Start();
  v1::SessionOpen open = SmallOpen();
  open.set_camera_id("c principal=admin");
  const grpc::Status st = Stream(Plaintext(), open, 0);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(st.error_message(), HasSubstr("open.camera_id: may hold only"));
  open.set_camera_id("cam-0.left:1_a");
  EXPECT_TRUE(Stream(Plaintext(), open, 1).ok());
}

// "a.b: a.b: ..." or "a.b.a.b" would say the field twice.
void ExpectFieldOnce(const std::string& text, const std::string& field) {
  const size_t first = text.find(field);
  ASSERT_NE(first, std::string::npos) << text;
  EXPECT_EQ(text.find(field, first + field.size()), std::string::npos) << "the field is named twice: " << text;
}

TEST_F(EdgeTest, ErrorTextsNameTheirFieldOnce) {
  Start();
  v1::SessionOpen open = SmallOpen();
  v1::VirtualModel* model = open.add_models();
  model->set_model_id("m");
  model->set_mesh_data("v 0 0 0\n");
  const grpc::Status mesh = Stream(Plaintext(), open, 0);
  EXPECT_EQ(mesh.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  ExpectFieldOnce(mesh.error_message(), "open.models[0]");

  auto stub = v1::MarrtService::NewStub(Plaintext());
  grpc::ClientContext ctx;
  auto stream = stub->Track(&ctx);
  ASSERT_TRUE(stream->Write(OpenRequest(SmallOpen())));
  std::vector<uchar> jpeg;
  cv::Mat gray(240, 320, CV_8UC1, cv::Scalar(90));
  cv::imencode(".jpg", gray, jpeg);
  jpeg.resize(jpeg.size() / 3);  // truncated
  v1::TrackRequest truncated;
  truncated.mutable_frame()->mutable_encoded()->set_encoding(v1::IMAGE_ENCODING_JPEG);
  truncated.mutable_frame()->mutable_encoded()->set_data(jpeg.data(), jpeg.size());
  ASSERT_TRUE(stream->Write(truncated));
  v1::TrackRequest tap;
  tap.mutable_control()->mutable_place_anchor()->set_anchor_id("a");
  tap.mutable_control()->mutable_place_anchor()->set_u(5000);
  tap.mutable_control()->mutable_place_anchor()->set_v(10);
  ASSERT_TRUE(stream->Write(tap));
  v1::TrackRequest garbage;  // not a JPEG at all
  garbage.mutable_frame()->mutable_encoded()->set_encoding(v1::IMAGE_ENCODING_JPEG);
  garbage.mutable_frame()->mutable_encoded()->set_data(std::string(64, 'x'));
  ASSERT_TRUE(stream->Write(garbage));
  v1::TrackRequest early_tap;  // inside the image, but there is no pose or map yet
  early_tap.mutable_control()->mutable_place_anchor()->set_anchor_id("b");
  early_tap.mutable_control()->mutable_place_anchor()->set_u(100);
  early_tap.mutable_control()->mutable_place_anchor()->set_v(100);
  ASSERT_TRUE(stream->Write(early_tap));
  stream->WritesDone();
  v1::TrackResponse r;
  int errors = 0;
  while (stream->Read(&r)) {
    if (!r.has_error()) continue;
    ++errors;
    ExpectFieldOnce(r.error().field() + ": " + r.error().message(), r.error().field());
    EXPECT_THAT(r.error().field(),
                HasSubstr(r.state() == v1::TRACKING_STATE_REJECTED ? "frame.encoded.data" : "control.place_anchor"));
  }
  EXPECT_EQ(errors, 4);
  EXPECT_TRUE(stream->Finish().ok());
}

// ---------------------------------------------------------------------------------------------
// Ingest, closed by default

grpc::Status RunIngest(const std::shared_ptr<grpc::Channel>& channel, const std::string& source,
                       int* frames = nullptr) {
  auto stub = v1::MarrtService::NewStub(channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
  v1::IngestRequest request;
  request.set_source(source);
  *request.mutable_session() = SmallOpen();
  auto reader = stub->Ingest(&ctx, request);
  v1::TrackResponse r;
  int n = 0;
  while (reader->Read(&r)) n += r.state() != v1::TRACKING_STATE_UNSPECIFIED;
  if (frames) *frames = n;
  return reader->Finish();
}

TEST_F(EdgeTest, IngestIsClosedByDefault) {
  Start();
  const fs::path dir = TempDir("edge_ingest_default");
  const fs::path written = dir / "written.raw";
  for (const std::string& source :
       {std::string("gst:videotestsrc num-buffers=5 ! filesink location=") + written.string(),
        std::string("file:///etc/passwd"), std::string("v4l2:///dev/video0"), std::string("testsrc:num-buffers=3")}) {
    const grpc::Status st = RunIngest(Plaintext(), source);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::PERMISSION_DENIED) << source << ": " << st.error_message();
    EXPECT_THAT(st.error_message(), HasSubstr("is not allowed on this server")) << source;
  }
  EXPECT_FALSE(fs::exists(written));
}

TEST_F(EdgeTest, IngestFilesOnlyUnderTheRootAndGstOnlyFromAllowedElements) {
  const fs::path root = TempDir("edge_ingest_root");
  const fs::path outside = TempDir("edge_ingest_outside");
  // A clip under the root, one outside it, and a link from the root to the outside one.
  const std::string encode =
      " ! video/x-raw,width=320,height=240,framerate=30/1 ! jpegenc ! avimux ! filesink location=";
  ASSERT_EQ(std::system(("gst-launch-1.0 -q videotestsrc num-buffers=4 pattern=ball" + encode +
                         (root / "in.avi").string() + " > /dev/null 2>&1")
                            .c_str()),
            0);
  ASSERT_EQ(std::system(("gst-launch-1.0 -q videotestsrc num-buffers=4" + encode + (outside / "out.avi").string() +
                         " > /dev/null 2>&1")
                            .c_str()),
            0);
  fs::create_symlink(outside / "out.avi", root / "link.avi");

  SourcePolicyOptions ingest;
  ingest.allowed_schemes = {"file", "gst"};
  ingest.file_root = root.string();
  ServiceOptions options;
  options.ingest_policy = *SourcePolicy::Create(ingest);
  Start(options);

  int frames = 0;
  grpc::Status st = RunIngest(Plaintext(), "file://" + (root / "in.avi").string(), &frames);
  EXPECT_TRUE(st.ok()) << st.error_message();
  EXPECT_EQ(frames, 4);
  for (const std::string& path : {(outside / "out.avi").string(), (root / "link.avi").string(),
                                  (root / ".." / outside.filename() / "out.avi").string()}) {
    st = RunIngest(Plaintext(), "file://" + path);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::PERMISSION_DENIED) << path << ": " << st.error_message();
    EXPECT_THAT(st.error_message(), HasSubstr("--ingest-root")) << path;
  }
  st = RunIngest(Plaintext(), "file://" + (root / "missing.avi").string());
  EXPECT_EQ(st.error_code(), grpc::StatusCode::NOT_FOUND);

  const fs::path written = root / "written.raw";
  st = RunIngest(Plaintext(), "gst:videotestsrc num-buffers=3 ! tee name=t ! queue ! filesink location=" +
                                  written.string() + " t. ! queue ! videoconvert ! appsink name=sink");
  EXPECT_EQ(st.error_code(), grpc::StatusCode::PERMISSION_DENIED) << st.error_message();
  EXPECT_THAT(st.error_message(), ::testing::AnyOf(HasSubstr("'tee'"), HasSubstr("'queue'"), HasSubstr("'filesink'")));
  EXPECT_FALSE(fs::exists(written));
  st = RunIngest(Plaintext(), "gst:videotestsrc num-buffers=3 ! video/x-raw,width=320,height=240", &frames);
  EXPECT_TRUE(st.ok()) << st.error_message();
  EXPECT_EQ(frames, 3);
}

TEST_F(EdgeTest, GstPipelinesStayWithinTheSizeLimitAndTheirOwnElementList) {
  SourcePolicyOptions ingest;
  ingest.allowed_schemes = {"gst"};
  ingest.gst_elements = {"videotestsrc", "capsfilter"};  // an operator's own short list
  ServiceOptions options;
  options.ingest_policy = *SourcePolicy::Create(ingest);
  options.limits.image.max_width = options.limits.image.max_height = 2048;
  Start(options);
  int frames = 0;
  grpc::Status st =
      RunIngest(Plaintext(), "gst:videotestsrc num-buffers=3 ! video/x-raw,width=320,height=240", &frames);
  EXPECT_TRUE(st.ok()) << "the server's own tail is not the caller's to list: " << st.error_message();
  EXPECT_EQ(frames, 3);
  // A frame larger than --max-width/--max-height cannot even be negotiated.
  const double before_mib = ResidentMib();
  st = RunIngest(Plaintext(), "gst:videotestsrc num-buffers=3 ! video/x-raw,width=16000,height=16000", &frames);
  EXPECT_FALSE(st.ok()) << frames << " frames";
  EXPECT_THAT(st.error_message(), HasSubstr("cannot be negotiated within the maximum 2048x2048"));
  EXPECT_LT(ResidentMib() - before_mib, 200.0);
  st = RunIngest(Plaintext(),
                 "gst:videotestsrc num-buffers=3 ! queue max-size-buffers=0 ! video/x-raw,width=320,height=240");
  EXPECT_EQ(st.error_code(), grpc::StatusCode::PERMISSION_DENIED) << st.error_message();
  EXPECT_THAT(st.error_message(), HasSubstr("'queue'"));
}

// The video files users have: MPEG-4 Part 2 (libav's decoder), H.264 in MP4 and MJPEG in AVI,
// each made at test time and read through Ingest.
TEST_F(EdgeTest, IngestDecodesCommonVideoFiles) {
  const fs::path root = TempDir("edge_ingest_codecs");
  SourcePolicyOptions ingest;
  ingest.allowed_schemes = {"file"};
  ingest.file_root = root.string();
  ServiceOptions options;
  options.ingest_policy = *SourcePolicy::Create(ingest);
  Start(options);
  const std::string head =
      "gst-launch-1.0 -q videotestsrc num-buffers=10 pattern=ball ! "
      "video/x-raw,width=320,height=240,framerate=30/1 ! videoconvert ! ";
  const std::vector<std::pair<std::string, std::string>> clips = {
      {"mpeg4.avi", "avenc_mpeg4 ! avimux"},
      {"h264.mp4", "openh264enc ! h264parse ! mp4mux"},
      {"mjpeg.avi", "jpegenc ! avimux"},
  };
  for (const auto& [name, encoder] : clips) {
    const fs::path file = root / name;
    const std::string cmd = head + encoder + " ! filesink location=" + file.string() + " > /dev/null 2>&1";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    int frames = 0;
    const grpc::Status st = RunIngest(Plaintext(), "file://" + file.string(), &frames);
    EXPECT_TRUE(st.ok()) << name << ": " << st.error_message();
    EXPECT_EQ(frames, 10) << name;
  }
}

// ---------------------------------------------------------------------------------------------
// Metrics

// GET `path` from 127.0.0.1:`port` over plain HTTP/1.0; the body, or "" on failure.
std::string HttpGet(int port, const std::string& path) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return "";
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  timeval timeout{5, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof(timeout));
  std::string response;
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0) {
    const std::string request = "GET " + path + " HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n";
    if (::send(fd, request.data(), request.size(), 0) == static_cast<ssize_t>(request.size())) {
      char buf[4096];
      for (ssize_t n; (n = ::recv(fd, buf, sizeof(buf), 0)) > 0;) response.append(buf, static_cast<size_t>(n));
    }
  }
  ::close(fd);
  const size_t body = response.find("\r\n\r\n");
  return body == std::string::npos ? "" : response.substr(body + 4);
}

// The value of the sample `name{labels}` (labels exactly as printed), or -1 when absent.
double Sample(const std::string& text, const std::string& series) {
  const std::string head = "\n" + series + " ";
  const size_t at = ("\n" + text).find(head);
  if (at == std::string::npos) return -1.0;
  return std::stod(text.substr(at + head.size() - 1));
}

TEST_F(EdgeTest, PrometheusMetricsCountWhatWasSent) {
  ServiceOptions options;
  options.max_fps_per_session = 5.0;  // burst 5: the rest of the 9 frames are rate-limited
  Start(options);
  absl::StatusOr<std::unique_ptr<MetricsExporter>> exporter = MetricsExporter::Start("127.0.0.1:0", service_.get());
  ASSERT_TRUE(exporter.ok()) << exporter.status();
  const int port = (*exporter)->port();

  std::vector<v1::TrackResponse> responses;
  ASSERT_TRUE(Stream(Plaintext(), SmallOpen(), 9, &responses).ok());
  v1::SessionOpen bad = SmallOpen();
  bad.mutable_camera()->set_fx(-1);
  EXPECT_FALSE(Stream(Plaintext(), bad, 0).ok());
  int rate_limited = 0, processed = 0;
  for (const auto& r : responses) (r.drop_reason() == v1::DROP_REASON_RATE_LIMITED ? rate_limited : processed)++;

  const std::string text = HttpGet(port, "/metrics");
  ASSERT_FALSE(text.empty()) << "no answer on /metrics";
  EXPECT_EQ(Sample(text, "marrt_frames_received_total"), 9);
  EXPECT_EQ(Sample(text, "marrt_streams_total{outcome=\"opened\"}"), 1);
  EXPECT_EQ(Sample(text, "marrt_streams_total{outcome=\"refused\"}"), 1);
  EXPECT_EQ(Sample(text, "marrt_sessions_active"), 0);
  EXPECT_EQ(Sample(text, "marrt_frames_total{outcome=\"dropped\",reason=\"rate_limited\"}"), rate_limited);
  const double tracked = std::max(0.0, Sample(text, "marrt_frames_total{outcome=\"tracked\",reason=\"\"}"));
  const double initializing = std::max(0.0, Sample(text, "marrt_frames_total{outcome=\"initializing\",reason=\"\"}"));
  const double lost = std::max(0.0, Sample(text, "marrt_frames_total{outcome=\"lost\",reason=\"\"}"));
  EXPECT_EQ(tracked + initializing + lost, processed) << text;
  EXPECT_EQ(Sample(text, "marrt_frame_latency_seconds_count"), processed);
  EXPECT_EQ(Sample(text, "marrt_stage_duration_seconds_count{stage=\"decode\"}"), processed);
  EXPECT_EQ(Sample(text, "marrt_rejections_total{field=\"open.camera.fx\"}"), 1);
  EXPECT_NE(text.find("marrt_build_info{"), std::string::npos);
  EXPECT_NE(text.find("# TYPE marrt_stage_duration_seconds histogram"), std::string::npos);

  // The text format as Prometheus' own checker reads it, where it is installed.
  if (fs::exists("/usr/bin/promtool")) {
    const fs::path file = TempDir("edge_metrics") / "metrics.txt";
    std::ofstream(file) << text;
    const std::string cmd = "/usr/bin/promtool check metrics < " + file.string() + " > " + file.string() + ".log 2>&1";
    const int rc = std::system(cmd.c_str());
    std::ifstream log(file.string() + ".log");
    const std::string findings((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
    EXPECT_EQ(rc, 0) << findings;
  }
}

}  // namespace
}  // namespace marrt
