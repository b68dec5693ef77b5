// marrt-server's gRPC side, apart from the service itself: the listening port and its
// credentials (plaintext, TLS, or mutual TLS with client certificates required and verified),
// keepalive, message limits, and the services served beside marrt.v1.MarrtService (health, with a
// status for "" and for "marrt.v1.MarrtService", and server reflection). Used by main.cc and by the
// tests, which start real servers on loopback with it.
#pragma once

#include <memory>
#include <string>

#include <grpcpp/grpcpp.h>

#include "absl/status/statusor.h"
#include "server/service/marrt_service.h"

namespace marrt {

struct GrpcServerOptions {
  std::string listen = "127.0.0.1:50051";  // port 0: a free port (see RunningServer::port)
  // TLS: both or neither. With a client CA, clients must present a certificate it signed.
  std::string tls_cert_file;
  std::string tls_key_file;
  std::string tls_client_ca_file;
  int max_message_mb = 32;
  // HTTP/2 keepalive pings on idle connections: a peer that does not answer within the timeout
  // is dropped, and its streams (and their session slots) end.
  double keepalive_time_s = 20.0;
  double keepalive_timeout_s = 10.0;
  // Pings a client may send on an idle connection, at most one per this interval (clients that
  // ping faster are sent GOAWAY).
  double min_client_ping_interval_s = 10.0;

  bool tls() const { return !tls_cert_file.empty(); }
  absl::Status Check() const;
};

struct RunningServer {
  std::unique_ptr<grpc::Server> server;
  int port = 0;
  std::string address;  // host:port as bound
};

absl::StatusOr<RunningServer> StartGrpcServer(const GrpcServerOptions& options, MarrtService* service);

// Health for the whole server ("") and for marrt.v1.MarrtService: what readiness probes ask
// (NOT_SERVING from the drain on). `kLivenessService` stays SERVING while the process serves
// gRPC, so a liveness probe does not kill a draining server.
inline constexpr char kLivenessService[] = "liveness";
void SetServing(grpc::Server* server, bool serving);

// A PEM file's text (at most 1 MiB); errors name the flag and the path.
absl::StatusOr<std::string> ReadPemFile(const std::string& path, const std::string& flag);

}  // namespace marrt
