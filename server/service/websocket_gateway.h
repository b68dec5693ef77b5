// marrt-server's WebSocket side (--http-listen): browsers cannot speak gRPC, so a socket at
// /v1/track carries Track's own messages — each binary WebSocket message one serialized
// TrackRequest (client → server) or TrackResponse (server → client), one session per socket —
// and static files (the web page) are served at /. Built on civetweb (Debian's libcivetweb).
//
// Every socket is bridged to a Track stream of the server's own gRPC service over its in-process
// channel, so validation, limits, errors, tokens, metrics and session ownership are exactly the
// gRPC side's. When the stream ends the last message is a text one, the final status as JSON —
// {"code": "INVALID_ARGUMENT", "message": "open.camera.fx: ..."} — and the socket closes with
// 1000 (OK) or 4000 + the gRPC status code (4003 INVALID_ARGUMENT, 4016 UNAUTHENTICATED, ...).
// Transport faults close at once: 1003 a text message, 1007 bytes that are not a TrackRequest,
// 1009 a message above the limit, 1013 past the socket limit, 1001 at shutdown.
// The token (browsers cannot set headers): the `access_token` query parameter, or a subprotocol
// `access_token.<token>` offered beside `marrt.v1`; it is sent on as `authorization: Bearer`.
// TLS with the gRPC side's certificate and key (browsers need a secure context for the camera
// anywhere but on localhost).
//
// Every close the gateway makes itself is counted in ServiceMetrics (marrt_websocket_closes_total,
// by reason: socket_limit, shutting_down, session_query, text_message, not_a_track_request,
// message_too_big, unexpected_opcode); a refused socket also counts as a refused stream, and a bad
// session query as a rejection of its field. What the Track stream refuses is counted there.
//
// Threads: civetweb gives each open socket one of its worker threads (small fixed stacks): its
// data handler only reassembles and parses a message and queues it (four at most; then the
// socket's reads wait). Each socket has two more: a writer handing the queue to the stream, and
// a reader writing the stream's responses to the socket.
#pragma once

#include <memory>
#include <string>

#include <grpcpp/grpcpp.h>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "server/service/service_metrics.h"

namespace marrt {

struct WebSocketGatewayOptions {
  std::string listen = "127.0.0.1:8080";  // HOST:PORT; port 0: a free port (see port())
  std::string document_root;              // static files served at / (empty: none, 404)
  int max_sockets = 16;                   // open /v1/track sockets at once; beyond: close 1013
  size_t max_message_bytes = 32u << 20;   // one reassembled message; beyond: close 1009
  // TLS (https:// and wss://): PEM certificate chain and key, both or neither — the gRPC side's.
  std::string tls_cert_file;
  std::string tls_key_file;
  // Where the OpenSSL 3 compatibility libraries for civetweb are (civetweb_openssl3/; main.cc:
  // <the executable's folder>/../lib/marrt). Needed with TLS only.
  std::string tls_compat_dir;
  bool tls() const { return !tls_cert_file.empty(); }
  absl::Status Check() const;
};

class WebSocketGateway {
 public:
  // `channel`: to the server's own MarrtService (grpc::Server::InProcessChannel); `metrics`: that
  // service's counters (not owned; outlives the gateway). Errors: the options (field named), a
  // document root that is not a folder, a port that cannot be bound.
  static absl::StatusOr<std::unique_ptr<WebSocketGateway>> Start(const WebSocketGatewayOptions& options,
                                                                 std::shared_ptr<grpc::Channel> channel,
                                                                 ServiceMetrics* metrics);
  ~WebSocketGateway();  // Shutdown(), then stops the server
  WebSocketGateway(const WebSocketGateway&) = delete;
  WebSocketGateway& operator=(const WebSocketGateway&) = delete;

  int port() const;
  // Refuses new sockets and ends the open ones: their streams are cancelled, their sockets close
  // with 1001.
  void Shutdown();

  struct Impl;

 private:
  explicit WebSocketGateway(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace marrt
