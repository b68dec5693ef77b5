// marrt-server: the MARRT pipeline as a gRPC streaming service. Clients push camera frames over
// Track and receive poses; see README.md for the flags and proto/marrt/v1/marrt.proto for the API.
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <thread>

#include <glog/logging.h>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/reflection.h"
#include "absl/flags/usage.h"
#include "absl/flags/usage_config.h"
#include "absl/strings/escaping.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_replace.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "server/core/register/egl_context.h"
#include "server/core/util/dashed_flags.h"
#include "server/core/util/version.h"
#include "server/service/grpc_server.h"
#include "server/service/log_setup.h"
#include "server/service/marrt_service.h"
#include "server/service/metrics_exporter.h"
#include "server/service/server_config.h"
#include "server/service/session_config_proto.h"
#include "server/service/websocket_gateway.h"

ABSL_FLAG(std::string, config, "",
          "YAML file: any of these flags by name, and session_defaults (pipeline options); flags given here win");
ABSL_FLAG(bool, print_config, false, "print the effective configuration (YAML) and exit");
ABSL_FLAG(std::string, log_level, "info", "debug, info, warning or error");
ABSL_FLAG(std::string, log_format, "text", "text (glog lines) or json (one object a line, with session, camera, peer)");
ABSL_FLAG(std::string, listen, "127.0.0.1:50051", "HOST:PORT to listen on (port 0: pick a free port and print it)");
ABSL_FLAG(int, max_sessions, 16, "most sessions held at once (Track and Ingest); beyond it RESOURCE_EXHAUSTED");
ABSL_FLAG(double, max_cpu_load, 0.0,
          "admission control: a new stream is refused (RESOURCE_EXHAUSTED, with a retry hint) when it would take the "
          "server's measured CPU load past this fraction of its usable cores (the container runs with 0.9); 0: off");
ABSL_FLAG(int, max_cameras_per_session, 4, "most cameras (streams) in one session, the creator's included");
ABSL_FLAG(int, max_calibrations, 2, "most Calibrate streams at once");
ABSL_FLAG(int, tracking_threads, 0,
          "threads that track every session's frames, taking turns frame by frame (0: the cores the server may use)");
ABSL_FLAG(int, max_width, 4096, "largest frame and camera width accepted, pixels (checked before decoding)");
ABSL_FLAG(int, max_height, 4096, "largest frame and camera height accepted, pixels (checked before decoding)");
ABSL_FLAG(int, max_message_mb, 32, "largest gRPC message accepted, MiB");
ABSL_FLAG(int, max_models, 16, "most virtual models one session may open with");
ABSL_FLAG(int, max_mesh_mb, 16, "most mesh_data bytes of one open, all models together, MiB");
ABSL_FLAG(int, max_frame_mb, 16, "most bytes of one frame's pixels (encoded or raw), MiB; larger frames are REJECTED");
ABSL_FLAG(double, max_fps_per_session, 240.0,
          "frames a second one stream may send (a second's worth in a burst); faster ones are DROPPED "
          "(RATE_LIMITED); 0: no limit");
ABSL_FLAG(double, idle_timeout_s, 30.0,
          "a Track stream that sends nothing for this long ends with DEADLINE_EXCEEDED and frees its slot; 0: never");
ABSL_FLAG(double, keepalive_time_s, 20.0, "HTTP/2 keepalive ping interval on idle connections, seconds");
ABSL_FLAG(double, keepalive_timeout_s, 10.0, "a peer that does not answer a keepalive ping within this is dropped");
ABSL_FLAG(double, shutdown_grace_s, 10.0,
          "on SIGINT/SIGTERM: health goes NOT_SERVING, open streams get a drain notice and this many seconds to "
          "move (their clients reconnect elsewhere) before they are ended with UNAVAILABLE");
ABSL_FLAG(std::string, server_id, "",
          "this server's name among replicas, sent to every stream (SessionStarted.server_id) and logged; empty: "
          "the host name");
ABSL_FLAG(std::string, metrics_listen, "",
          "HOST:PORT for Prometheus metrics (GET /metrics; port 0: a free port, printed); empty: none");
ABSL_FLAG(std::string, http_listen, "",
          "HOST:PORT for browsers: WebSocket /v1/track carrying Track's messages, and --http-root's files at / "
          "(port 0: a free port, printed; TLS with --tls-cert); empty: none");
ABSL_FLAG(std::string, http_root, "",
          "folder of static files served at / with --http-listen; empty: the browser client shipped with the "
          "server (<prefix>/share/marrt/web); 'none': no files");
ABSL_FLAG(std::string, tls_cert, "", "PEM certificate chain: serve TLS (with --tls-key)");
ABSL_FLAG(std::string, tls_key, "", "PEM private key of --tls-cert");
ABSL_FLAG(std::string, tls_client_ca, "", "PEM CA: require client certificates it signed (mutual TLS)");
ABSL_FLAG(std::string, auth_tokens, "",
          "file of bearer tokens, one `token [principal]` a line: every rpc but health must carry one");
ABSL_FLAG(std::string, ingest_allow, "rtsp,http,https",
          "source schemes Ingest callers may use: any of v4l2,rtsp,file,http,https,testsrc,gst");
ABSL_FLAG(std::string, ingest_root, "", "file: sources must lie under this folder (needs file in --ingest-allow)");
ABSL_FLAG(std::string, ingest_gst_elements, "",
          "comma-separated GStreamer elements gst: pipelines may use (empty: the built-in allow-list)");

namespace {

// The flags marrt-server declares (not absl's or glog's own).
bool IsServerFlag(const absl::CommandLineFlag& flag) {
  return absl::EndsWith(flag.Filename(), "server/main.cc") && flag.Name() != "config" && flag.Name() != "print_config";
}

// The flags named on the command line (`--name`, `--name=v`, `--noname`), underscored.
std::set<std::string> FlagsOnCommandLine(int argc, char** argv) {
  std::set<std::string> names;
  for (int i = 1; i < argc; ++i) {
    absl::string_view arg = argv[i];
    if (!absl::ConsumePrefix(&arg, "--")) continue;
    const std::string name(arg.substr(0, arg.find('=')));
    names.insert(name);
    if (absl::StartsWith(name, "no")) names.insert(name.substr(2));
  }
  return names;
}

// The file's keys as flags, where the command line did not set them; errors name the key.
absl::Status ApplyConfigFile(const marrt::ServerConfigFile& file, const std::string& path,
                             const std::set<std::string>& on_command_line) {
  for (const auto& [name, value] : file.flags) {
    absl::CommandLineFlag* flag = absl::FindCommandLineFlag(name);
    if (flag == nullptr || !IsServerFlag(*flag)) {
      return absl::InvalidArgumentError(absl::StrCat(path, ": unknown key '", absl::StrReplaceAll(name, {{"_", "-"}}),
                                                     "' (the keys are marrt-server's flags; see --help)"));
    }
    if (on_command_line.count(name) != 0) continue;
    std::string error;
    if (!flag->ParseFrom(value, &error)) {
      return absl::InvalidArgumentError(
          absl::StrCat(path, ": ", absl::StrReplaceAll(name, {{"_", "-"}}), ": '", value, "': ", error));
    }
  }
  return absl::OkStatus();
}

void PrintConfig(const marrt::ServerConfigFile& file) {
  std::map<std::string, std::string> values;
  for (const auto& [name, flag] : absl::GetAllFlags()) {
    if (IsServerFlag(*flag)) values[absl::StrReplaceAll(name, {{"_", "-"}})] = flag->CurrentValue();
  }
  std::printf("# marrt-server configuration in effect (%s)\n", marrt::VersionString("marrt-server").c_str());
  for (const auto& [name, value] : values) std::printf("%s: \"%s\"\n", name.c_str(), absl::CEscape(value).c_str());
  std::printf("session_defaults: %s\n", marrt::SessionDefaultsText(file.session_defaults).c_str());
}

// The machine's host name (a pod's name under Kubernetes, a container's id under compose).
std::string HostName() {
  char name[256] = {};
  if (gethostname(name, sizeof(name) - 1) != 0) return "marrt-server";
  return name;
}

// The server's configuration from the flags; errors say which flag is wrong.
absl::StatusOr<marrt::ServiceOptions> ServiceOptionsFromFlags(const marrt::ServerConfigFile& file) {
  marrt::ServiceOptions options;
  absl::StatusOr<marrt::PipelineOptions> defaults = marrt::ApplySessionDefaults(file, options.pipeline_defaults);
  if (!defaults.ok()) return defaults.status();
  options.pipeline_defaults = *std::move(defaults);
  options.max_sessions = absl::GetFlag(FLAGS_max_sessions);
  options.max_cameras_per_session = absl::GetFlag(FLAGS_max_cameras_per_session);
  options.capacity.max_cpu_load = absl::GetFlag(FLAGS_max_cpu_load);
  options.max_calibrations = absl::GetFlag(FLAGS_max_calibrations);
  options.tracking_threads = absl::GetFlag(FLAGS_tracking_threads);
  options.limits.image.max_width = absl::GetFlag(FLAGS_max_width);
  options.limits.image.max_height = absl::GetFlag(FLAGS_max_height);
  options.limits.max_models = absl::GetFlag(FLAGS_max_models);
  options.limits.max_mesh_bytes = static_cast<int64_t>(absl::GetFlag(FLAGS_max_mesh_mb)) << 20;
  options.limits.max_frame_bytes = static_cast<int64_t>(absl::GetFlag(FLAGS_max_frame_mb)) << 20;
  options.max_fps_per_session = absl::GetFlag(FLAGS_max_fps_per_session);
  options.idle_timeout_s = absl::GetFlag(FLAGS_idle_timeout_s);
  if (!(options.idle_timeout_s >= 0.0)) return absl::InvalidArgumentError("--idle-timeout-s must be >= 0");
  options.server_id = absl::GetFlag(FLAGS_server_id);
  if (options.server_id.empty()) options.server_id = HostName();
  if (absl::Status st = marrt::CheckIdName("--server-id", options.server_id); !st.ok()) return st;

  marrt::SourcePolicyOptions ingest;
  absl::StatusOr<std::set<std::string>> schemes =
      marrt::SourcePolicyOptions::ParseSchemes(absl::GetFlag(FLAGS_ingest_allow));
  if (!schemes.ok()) return schemes.status();
  ingest.allowed_schemes = *schemes;
  ingest.file_root = absl::GetFlag(FLAGS_ingest_root);
  if (const std::string elements = absl::GetFlag(FLAGS_ingest_gst_elements); !elements.empty()) {
    ingest.gst_elements.clear();
    for (absl::string_view e : absl::StrSplit(elements, ',', absl::SkipWhitespace())) {
      ingest.gst_elements.insert(std::string(absl::StripAsciiWhitespace(e)));
    }
  }
  absl::StatusOr<marrt::SourcePolicy> policy = marrt::SourcePolicy::Create(ingest);
  if (!policy.ok()) return policy.status();
  options.ingest_policy = *std::move(policy);

  if (const std::string path = absl::GetFlag(FLAGS_auth_tokens); !path.empty()) {
    absl::StatusOr<marrt::TokenTable> tokens = marrt::TokenTable::Load(path);
    if (!tokens.ok()) return tokens.status();
    options.tokens = std::make_shared<const marrt::TokenTable>(*std::move(tokens));
  }
  if (absl::Status st = options.Check(); !st.ok()) return st;
  return options;
}

marrt::GrpcServerOptions GrpcOptionsFromFlags() {
  marrt::GrpcServerOptions grpc_options;
  grpc_options.listen = absl::GetFlag(FLAGS_listen);
  grpc_options.tls_cert_file = absl::GetFlag(FLAGS_tls_cert);
  grpc_options.tls_key_file = absl::GetFlag(FLAGS_tls_key);
  grpc_options.tls_client_ca_file = absl::GetFlag(FLAGS_tls_client_ca);
  grpc_options.max_message_mb = absl::GetFlag(FLAGS_max_message_mb);
  grpc_options.keepalive_time_s = absl::GetFlag(FLAGS_keepalive_time_s);
  grpc_options.keepalive_timeout_s = absl::GetFlag(FLAGS_keepalive_timeout_s);
  return grpc_options;
}

void LogLimits(const marrt::ServiceOptions& o, const marrt::GrpcServerOptions& g) {
  LOG(INFO) << "limits: sessions " << o.max_sessions
            << (o.capacity.max_cpu_load > 0
                    ? absl::StrCat(" and CPU load ", o.capacity.max_cpu_load, " of ", marrt::UsableCores(), " cores")
                    : std::string(" (no CPU admission control)"))
            << ", cameras/session " << o.max_cameras_per_session << ", calibrations " << o.max_calibrations
            << ", tracking threads " << marrt::TrackingThreads(o.tracking_threads) << ", frame "
            << o.limits.image.max_width << "x" << o.limits.image.max_height << ", message " << g.max_message_mb
            << " MiB, models " << o.limits.max_models << ", mesh " << (o.limits.max_mesh_bytes >> 20) << " MiB, frame "
            << (o.limits.max_frame_bytes >> 20) << " MiB, fps/session "
            << (o.max_fps_per_session > 0 ? absl::StrCat(o.max_fps_per_session) : "unlimited") << ", idle timeout "
            << (o.idle_timeout_s > 0 ? absl::StrCat(o.idle_timeout_s, " s") : "none") << ", keepalive "
            << g.keepalive_time_s << " s + " << g.keepalive_timeout_s << " s";
  LOG(INFO) << "security: " << (g.tls() ? (g.tls_client_ca_file.empty() ? "TLS" : "mutual TLS") : "plaintext") << ", "
            << (o.tokens ? absl::StrCat(o.tokens->size(), " bearer token(s)") : "no tokens") << "; Ingest may open "
            << absl::StrJoin(o.ingest_policy.options().allowed_schemes, ",")
            << (o.ingest_policy.options().file_root.empty()
                    ? ""
                    : absl::StrCat(" (file: under ", o.ingest_policy.options().file_root, ")"));
  if (o.tokens && !g.tls()) LOG(WARNING) << "bearer tokens travel in plaintext: use --tls-cert/--tls-key off loopback";
}

}  // namespace

int main(int argc, char** argv) {
  absl::SetProgramUsageMessage(
      "marrt-server: markerless AR tracking as a gRPC service.\n"
      "  marrt-server [--listen 127.0.0.1:50051] [--max-sessions 16] [--tls-cert F --tls-key F] [--auth-tokens F]\n"
      "Serves marrt.v1.MarrtService, grpc.health.v1.Health and server reflection.");
  absl::FlagsUsageConfig usage;
  usage.version_string = [] { return marrt::VersionString("marrt-server") + "\n"; };
  absl::SetFlagsUsageConfig(usage);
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

  marrt::ServerConfigFile file;
  if (const std::string path = absl::GetFlag(FLAGS_config); !path.empty()) {
    absl::StatusOr<marrt::ServerConfigFile> loaded = marrt::LoadServerConfig(path);
    absl::Status applied =
        loaded.ok() ? ApplyConfigFile(*loaded, path, FlagsOnCommandLine(flags.argc(), flags.argv())) : loaded.status();
    if (!applied.ok()) {
      std::cerr << "marrt-server: " << applied.message() << "\n";
      return 2;
    }
    file = *std::move(loaded);
  }
  if (absl::Status st = marrt::SetUpLogging(absl::GetFlag(FLAGS_log_level), absl::GetFlag(FLAGS_log_format));
      !st.ok()) {
    std::cerr << "marrt-server: " << st.message() << "\n";
    return 2;
  }
  absl::StatusOr<marrt::ServiceOptions> options = ServiceOptionsFromFlags(file);
  if (!options.ok()) {
    std::cerr << "marrt-server: " << options.status().message() << "\n";
    return 2;
  }
  const marrt::GrpcServerOptions grpc_options = GrpcOptionsFromFlags();
  if (absl::Status st = grpc_options.Check(); !st.ok()) {
    std::cerr << "marrt-server: " << st.message() << "\n";
    return 2;
  }
  if (absl::GetFlag(FLAGS_print_config)) {
    PrintConfig(file);
    return 0;
  }
  LOG(INFO) << marrt::VersionString("marrt-server");
  LogLimits(*options, grpc_options);

  // The Inserter needs OpenGL ES 3 on a headless EGL display: say at start-up whether composited
  // frames can be served (sessions that ask for them are refused when not).
  if (absl::StatusOr<std::unique_ptr<marrt::EglContext>> egl = marrt::EglContext::Create(); egl.ok()) {
    LOG(INFO) << "composited frames: OpenGL ES on " << (*egl)->Renderer() << " (EGL " << (*egl)->Platform() << ")";
  } else {
    LOG(WARNING) << "composited frames are refused: no OpenGL ES 3 context: " << egl.status().message();
  }

  marrt::MarrtService service(*options);
  absl::StatusOr<marrt::RunningServer> running = marrt::StartGrpcServer(grpc_options, &service);
  if (!running.ok()) {
    std::cerr << "marrt-server: " << running.status().message() << "\n";
    return 1;
  }
  std::unique_ptr<marrt::MetricsExporter> metrics;
  if (const std::string listen = absl::GetFlag(FLAGS_metrics_listen); !listen.empty()) {
    absl::StatusOr<std::unique_ptr<marrt::MetricsExporter>> exporter = marrt::MetricsExporter::Start(listen, &service);
    if (!exporter.ok()) {
      std::cerr << "marrt-server: " << exporter.status().message() << "\n";
      return 1;
    }
    metrics = *std::move(exporter);
    std::printf("marrt-server metrics on %s:%d/metrics\n", listen.substr(0, listen.rfind(':')).c_str(),
                metrics->port());
  }
  std::unique_ptr<marrt::WebSocketGateway> gateway;
  if (const std::string listen = absl::GetFlag(FLAGS_http_listen); !listen.empty()) {
    marrt::WebSocketGatewayOptions http;
    http.listen = listen;
    const std::filesystem::path prefix = std::filesystem::canonical("/proc/self/exe").parent_path().parent_path();
    http.document_root = absl::GetFlag(FLAGS_http_root);
    if (http.document_root.empty()) {
      const std::filesystem::path shipped = prefix / "share" / "marrt" / "web";
      if (std::filesystem::is_regular_file(shipped / "index.html")) {
        http.document_root = shipped.string();
      } else {
        LOG(WARNING) << "no browser client at " << shipped.string()
                     << " (built by the marrt_web target, which needs npm): --http-listen serves /v1/track only";
      }
    } else if (http.document_root == "none") {
      http.document_root.clear();
    }
    http.max_sockets = options->max_sessions;
    http.max_message_bytes = static_cast<size_t>(grpc_options.max_message_mb) << 20;
    http.tls_cert_file = grpc_options.tls_cert_file;
    http.tls_key_file = grpc_options.tls_key_file;
    http.tls_compat_dir = (prefix / "lib" / "marrt").string();
    grpc::ChannelArguments channel_args;
    channel_args.SetMaxReceiveMessageSize(-1);
    channel_args.SetMaxSendMessageSize(-1);
    absl::StatusOr<std::unique_ptr<marrt::WebSocketGateway>> started = marrt::WebSocketGateway::Start(
        http, running->server->InProcessChannel(channel_args), service.mutable_metrics());
    if (!started.ok()) {
      std::cerr << "marrt-server: " << started.status().message() << "\n";
      return 1;
    }
    gateway = *std::move(started);
    std::printf("marrt-server http on %s:%d (%s /v1/track%s)\n", listen.substr(0, listen.rfind(':')).c_str(),
                gateway->port(), http.tls() ? "TLS: wss://" : "ws://",
                http.document_root.empty() ? "" : ", files at /");
  }
  std::printf("marrt-server listening on %s\n", running->address.c_str());
  std::fflush(stdout);

  int sig = 0;
  sigwait(&signals, &sig);
  const char* signal_name = sig == SIGINT ? "SIGINT" : "SIGTERM";
  LOG(INFO) << "received " << signal_name << "; health goes NOT_SERVING";
  marrt::SetServing(running->server.get(), false);
  // The drain: open streams are told and get the grace to move (their clients reconnect, and a
  // balancer sends them elsewhere); the ones still open after it are ended.
  const double grace_s = absl::GetFlag(FLAGS_shutdown_grace_s);
  const int told = service.BeginDrain(grace_s, absl::StrCat("the server is shutting down (", signal_name, ")"));
  LOG(INFO) << "draining: " << told << " open stream(s) told; they have " << grace_s << " s";
  const auto drain_end = std::chrono::steady_clock::now() + std::chrono::duration<double>(grace_s);
  while (service.active_streams() > 0 && std::chrono::steady_clock::now() < drain_end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  service.BeginShutdown();
  // What is left answers its pending frames; a stream that cannot within this is cancelled.
  constexpr std::chrono::seconds kFinishTime(2);
  running->server->Shutdown(std::chrono::system_clock::now() + kFinishTime);
  running->server->Wait();
  gateway.reset();  // its streams have ended with the service's; any socket left closes with 1001
  LOG(INFO) << "stopped: " << service.metrics().Summary();
  return 0;
}
