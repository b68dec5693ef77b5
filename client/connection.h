// The client's channel to marrt-server: plaintext or TLS (a CA to verify the server with, an
// optional client certificate for mutual TLS, an optional name to verify instead of the host),
// a bearer token read from a file and sent with every call (`authorization: Bearer …`, never
// on the command line), keepalive pings, and the largest message it accepts.
#pragma once

#include <memory>
#include <string>

#include <grpcpp/grpcpp.h>

#include "absl/status/statusor.h"

namespace marrt::client {

struct ConnectionOptions {
  std::string address = "127.0.0.1:50051";
  double connect_timeout_s = 10.0;
  std::string tls_ca_file;    // PEM CA that signed the server's certificate: use TLS
  std::string tls_cert_file;  // PEM client certificate (mutual TLS), with tls_key_file
  std::string tls_key_file;
  std::string tls_server_name;  // the name the server's certificate must carry (default: the host)
  std::string token_file;       // the first non-comment line is the bearer token
  int max_receive_mb = 64;
  double keepalive_time_s = 30.0;  // 0: no keepalive pings
  // A connection of this channel's own, not shared with other channels to the same address (gRPC
  // shares them by default): what separate devices have, as marrt-load's sessions need.
  bool own_connection = false;
  bool tls() const { return !tls_ca_file.empty(); }
  absl::Status Check() const;
};

// A connected channel, waiting up to connect_timeout_s; errors name the address and the cause.
absl::StatusOr<std::shared_ptr<grpc::Channel>> Connect(const ConnectionOptions& options);

// The server's health (grpc.health.v1, `service` "" for the whole server): "SERVING", ...
absl::StatusOr<std::string> CheckHealth(const ConnectionOptions& options, const std::string& service = "");

}  // namespace marrt::client
