// marrt-server: the MARRT pipeline as a gRPC streaming service. Clients push camera frames over
// Track and receive poses; see README.md for the flags and proto/marrt/v1/marrt.proto for the API.
#include <signal.h>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>
#include <thread>

#include <glog/logging.h>
#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "absl/strings/str_cat.h"
#include "server/core/util/dashed_flags.h"
#include "server/core/register/egl_context.h"
#include "server/service/marrt_service.h"

ABSL_FLAG(std::string, listen, "127.0.0.1:50051", "HOST:PORT to listen on (port 0: pick a free port and print it)");
ABSL_FLAG(int, max_sessions, 16, "most sessions held at once; beyond it Track answers RESOURCE_EXHAUSTED");
ABSL_FLAG(int, max_width, 4096, "largest frame width accepted, pixels (checked before decoding)");
ABSL_FLAG(int, max_height, 4096, "largest frame height accepted, pixels (checked before decoding)");
ABSL_FLAG(int, max_message_mb, 32, "largest gRPC message accepted, MiB");
ABSL_FLAG(double, shutdown_grace_s, 10.0, "on SIGINT/SIGTERM, seconds open streams get to finish");

int main(int argc, char** argv) {
  absl::SetProgramUsageMessage(
      "marrt-server: markerless AR tracking as a gRPC service.\n"
      "  marrt-server [--listen 127.0.0.1:50051] [--max-sessions 16]\n"
      "Serves marrt.v1.Marrt, grpc.health.v1.Health and server reflection.");
  marrt::DashedFlags flags(argc, argv);
  absl::ParseCommandLine(flags.argc(), flags.argv());
  google::InitGoogleLogging(argv[0]);
  FLAGS_logtostderr = true;

  // Signals go to one thread that waits for them; every other thread (gRPC's, the workers)
  // inherits the blocked mask.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  marrt::ServiceOptions options;
  options.max_sessions = absl::GetFlag(FLAGS_max_sessions);
  options.image_limits.max_width = absl::GetFlag(FLAGS_max_width);
  options.image_limits.max_height = absl::GetFlag(FLAGS_max_height);
  if (absl::Status st = options.Check(); !st.ok()) {
    std::cerr << "marrt-server: " << st.message() << "\n";
    return 2;
  }
  if (absl::GetFlag(FLAGS_max_message_mb) < 1) {
    std::cerr << "marrt-server: --max-message-mb must be at least 1\n";
    return 2;
  }

  // The Inserter needs OpenGL ES 3 on a headless EGL display: say at start-up whether composited
  // frames can be served (sessions that ask for them are refused when not).
  if (absl::StatusOr<std::unique_ptr<marrt::EglContext>> egl = marrt::EglContext::Create(); egl.ok()) {
    LOG(INFO) << "composited frames: OpenGL ES on " << (*egl)->Renderer() << " (EGL " << (*egl)->Platform() << ")";
  } else {
    LOG(WARNING) << "composited frames are refused: no OpenGL ES 3 context: " << egl.status().message();
  }

  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  marrt::MarrtService service(options);
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort(absl::GetFlag(FLAGS_listen), grpc::InsecureServerCredentials(), &port);
  builder.SetMaxReceiveMessageSize(absl::GetFlag(FLAGS_max_message_mb) << 20);
  builder.RegisterService(&service);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (!server || port == 0) {
    std::cerr << "marrt-server: cannot listen on " << absl::GetFlag(FLAGS_listen) << "\n";
    return 1;
  }
  server->GetHealthCheckService()->SetServingStatus(true);
  const std::string listen = absl::GetFlag(FLAGS_listen);
  const std::string host = listen.substr(0, listen.rfind(':'));
  std::printf("marrt-server listening on %s:%d\n", host.c_str(), port);
  std::fflush(stdout);

  int sig = 0;
  sigwait(&signals, &sig);
  LOG(INFO) << "received " << (sig == SIGINT ? "SIGINT" : "SIGTERM") << "; health goes NOT_SERVING";
  server->GetHealthCheckService()->SetServingStatus(false);
  service.BeginShutdown();
  const auto grace = std::chrono::duration<double>(absl::GetFlag(FLAGS_shutdown_grace_s));
  server->Shutdown(std::chrono::system_clock::now() + std::chrono::duration_cast<std::chrono::milliseconds>(grace));
  server->Wait();
  LOG(INFO) << "stopped: " << service.metrics().Summary();
  return 0;
}
