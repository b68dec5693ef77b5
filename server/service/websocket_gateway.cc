#include "server/service/websocket_gateway.h"

#include <civetweb.h>
#include <dlfcn.h>
#include <openssl/ssl.h>

#include <algorithm>
#include <cstring>
#include <deque>
#include <filesystem>
#include <set>
#include <thread>
#include <vector>

#include <glog/logging.h>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "absl/synchronization/mutex.h"
#include "marrt/v1/marrt.grpc.pb.h"
#include "server/core/util/field_error.h"
#include "server/service/session_affinity.h"
#include "server/service/session_config_proto.h"

namespace marrt {
namespace {

constexpr char kTrackPath[] = "/v1/track";
constexpr char kSubprotocol[] = "marrt.v1";
constexpr char kTokenSubprotocolPrefix[] = "access_token.";
constexpr size_t kMaxTokenBytes = 4096;
// The session id a browser's socket is routed by: `/v1/track?session=ID` (session_affinity.h).
constexpr char kSessionQuery[] = "session";
constexpr char kSessionField[] = "query parameter session";
// A close frame's reason: at most 123 bytes (RFC 6455 5.5: control frames carry 125).
constexpr size_t kMaxCloseReason = 123;

// WebSocket close codes (RFC 6455 7.4.1).
constexpr int kCloseNormal = 1000;
constexpr int kCloseGoingAway = 1001;
constexpr int kCloseProtocolError = 1002;
constexpr int kCloseUnsupportedData = 1003;
constexpr int kCloseInvalidPayload = 1007;
constexpr int kCloseTooBig = 1009;
constexpr int kCloseTryAgainLater = 1013;
constexpr int kCloseStatusBase = 4000;  // + the gRPC status code

using TrackStream = grpc::ClientReaderWriter<v1::TrackRequest, v1::TrackResponse>;

// One /v1/track socket and the Track stream it is bridged to.
struct Socket {
  explicit Socket(mg_connection* c) : conn(c) {}
  mg_connection* const conn;
  absl::Mutex mu;
  bool closed ABSL_GUARDED_BY(mu) = false;  // civetweb is done with `conn`: nothing may write to it
  bool close_sent ABSL_GUARDED_BY(mu) = false;
  bool refused = false;  // over the socket limit or shutting down: closed at once, no stream
  // The worker thread's: a message's fragments until its last one.
  std::string pending;
  bool in_message = false;
  grpc::ClientContext context;
  absl::Mutex stream_mu;  // Write (writer thread) against Finish (reader thread)
  std::unique_ptr<TrackStream> stream;
  // Whole requests, from civetweb's worker (small fixed stacks, one per socket) to the writer
  // thread that hands them to gRPC. A full queue makes the worker wait: the socket's reads pause.
  static constexpr size_t kMaxQueued = 4;
  absl::Mutex queue_mu;
  std::deque<v1::TrackRequest> queue ABSL_GUARDED_BY(queue_mu);
  bool queue_done ABSL_GUARDED_BY(queue_mu) = false;  // the stream or the socket ended: no more writes
  std::thread writer;
  std::thread reader;

  void EndQueue() {
    absl::MutexLock lock(&queue_mu);
    queue_done = true;
  }
};

// Writes one frame while civetweb still holds the connection; false once it does not.
bool Send(Socket* s, int opcode, const char* data, size_t size) {
  absl::MutexLock lock(&s->mu);
  if (s->closed || s->close_sent) return false;
  return mg_websocket_write(s->conn, opcode, data, size) > 0;
}

void SendClose(Socket* s, int code, absl::string_view reason) {
  std::string payload;
  payload.push_back(static_cast<char>((code >> 8) & 0xff));
  payload.push_back(static_cast<char>(code & 0xff));
  size_t kept = std::min(reason.size(), kMaxCloseReason);
  // Cut at a character boundary: a reason that is not UTF-8 fails the whole connection.
  while (kept < reason.size() && kept > 0 && (static_cast<unsigned char>(reason[kept]) & 0xc0) == 0x80) --kept;
  payload.append(reason.data(), kept);
  absl::MutexLock lock(&s->mu);
  if (s->closed || s->close_sent) return;
  mg_websocket_write(s->conn, MG_WEBSOCKET_OPCODE_CONNECTION_CLOSE, payload.data(), payload.size());
  s->close_sent = true;
}

std::string JsonEscaped(absl::string_view text) {
  std::string out;
  for (const char c : text) {
    if (c == '"' || c == '\\') {
      out.push_back('\\');
      out.push_back(c);
    } else if (static_cast<unsigned char>(c) < 0x20) {
      absl::StrAppend(&out, " ");
    } else {
      out.push_back(c);
    }
  }
  return out;
}

// The name of a gRPC status code ("INVALID_ARGUMENT"): gRPC and absl share the canonical codes.
std::string CodeName(grpc::StatusCode code) {
  const std::string name = absl::StatusCodeToString(static_cast<absl::StatusCode>(code));
  return name.empty() ? absl::StrCat("CODE_", static_cast<int>(code)) : name;
}

// A token is printable ASCII without spaces (what a bearer token may hold); anything else is
// dropped, and the gRPC side then answers UNAUTHENTICATED when it requires one.
bool PlausibleToken(absl::string_view token) {
  return !token.empty() && token.size() <= kMaxTokenBytes &&
         std::all_of(token.begin(), token.end(), [](char c) { return c > 0x20 && c < 0x7f; });
}

// The token of a socket: the access_token query parameter, else an access_token.<token>
// subprotocol offer.
std::string TokenOf(const mg_connection* conn) {
  const mg_request_info* info = mg_get_request_info(conn);
  if (info->query_string != nullptr) {
    std::vector<char> buffer(kMaxTokenBytes + 1);
    const int n =
        mg_get_var(info->query_string, std::strlen(info->query_string), "access_token", buffer.data(), buffer.size());
    if (n > 0) return std::string(buffer.data(), static_cast<size_t>(n));
  }
  if (const char* offered = mg_get_header(conn, "Sec-WebSocket-Protocol"); offered != nullptr) {
    for (absl::string_view name : absl::StrSplit(offered, ',')) {
      name = absl::StripAsciiWhitespace(name);
      if (absl::ConsumePrefix(&name, kTokenSubprotocolPrefix)) return std::string(name);
    }
  }
  return "";
}

// The socket's `session` query parameter, which a balancer in front of the gateway hashes on as
// it does on gRPC's x-marrt-session header: empty when there is none, an error naming it when it
// is no id (the gRPC side then holds it to the open's session id, as it does the header).
absl::StatusOr<std::string> SessionOf(const mg_connection* conn) {
  const mg_request_info* info = mg_get_request_info(conn);
  if (info->query_string == nullptr) return std::string();
  std::vector<char> buffer(kMaxIdNameBytes + 2);
  const int n =
      mg_get_var(info->query_string, std::strlen(info->query_string), kSessionQuery, buffer.data(), buffer.size());
  if (n == -1) return std::string();  // not given
  if (n < 0 || static_cast<size_t>(n) > kMaxIdNameBytes) {
    return InvalidField(kSessionField, absl::StrCat("is longer than ", kMaxIdNameBytes, " characters"));
  }
  const std::string session(buffer.data(), static_cast<size_t>(n));
  if (absl::Status s = CheckIdName(kSessionField, session); !s.ok()) return s;
  return session;
}

// The final status of a socket's session, as the last text message and the close code.
void SendFinalStatus(Socket* s, const grpc::Status& status) {
  const std::string final_status = absl::StrCat("{\"code\": \"", CodeName(status.error_code()), "\", \"message\": \"",
                                                JsonEscaped(status.error_message()), "\"}");
  Send(s, MG_WEBSOCKET_OPCODE_TEXT, final_status.data(), final_status.size());
  SendClose(s, status.ok() ? kCloseNormal : kCloseStatusBase + static_cast<int>(status.error_code()),
            status.error_message());
}

}  // namespace

absl::Status WebSocketGatewayOptions::Check() const {
  if (listen.empty() || listen.find(':') == std::string::npos) {
    return InvalidField("listen", absl::StrCat("'", listen, "' must be HOST:PORT"));
  }
  if (max_sockets < 1 || max_sockets > 1024) return InvalidField("max_sockets", "must lie in [1, 1024]");
  if (max_message_bytes < 1024) return InvalidField("max_message_bytes", "must be at least 1024");
  if (tls_cert_file.empty() != tls_key_file.empty()) {
    return InvalidField("tls_cert_file", "and tls_key_file go together: give both or neither");
  }
  if (tls() && tls_compat_dir.empty()) return InvalidField("tls_compat_dir", "is needed with TLS");
  if (!document_root.empty() && !std::filesystem::is_directory(document_root)) {
    return InvalidField("document_root", absl::StrCat("'", document_root, "' is not a folder"));
  }
  return absl::OkStatus();
}

struct WebSocketGateway::Impl {
  WebSocketGatewayOptions options;
  ServiceMetrics* metrics = nullptr;
  std::unique_ptr<v1::MarrtService::Stub> stub;
  mg_context* context = nullptr;
  int port = 0;
  absl::Mutex mu;
  std::set<Socket*> sockets ABSL_GUARDED_BY(mu);
  bool shutting_down ABSL_GUARDED_BY(mu) = false;
  // civetweb keeps pointers to these for the server's life.
  const char* subprotocol_names[1] = {kSubprotocol};
  mg_websocket_subprotocols subprotocols{1, subprotocol_names};

  // civetweb's SSL_CTX gets the certificate chain and key from their own files (civetweb alone
  // wants one PEM holding both). 1: set up; -1: TLS fails to start.
  static int InitSsl(void* ssl_context, void* self) {
    auto* ctx = static_cast<SSL_CTX*>(ssl_context);
    const WebSocketGatewayOptions& o = static_cast<Impl*>(self)->options;
    const bool ok = SSL_CTX_use_certificate_chain_file(ctx, o.tls_cert_file.c_str()) == 1 &&
                    SSL_CTX_use_PrivateKey_file(ctx, o.tls_key_file.c_str(), SSL_FILETYPE_PEM) == 1 &&
                    SSL_CTX_check_private_key(ctx) == 1;
    return ok ? 1 : -1;
  }

  static int OnConnect(const mg_connection* /*conn*/, void* /*self*/) {
    return 0;
  }  // refusals come after the handshake
  static void OnReady(mg_connection* conn, void* self) { static_cast<Impl*>(self)->Ready(conn); }
  static int OnData(mg_connection* conn, int bits, char* data, size_t size, void* self) {
    return static_cast<Impl*>(self)->Data(conn, bits, data, size) ? 1 : 0;
  }
  static void OnClose(const mg_connection* conn, void* self) { static_cast<Impl*>(self)->Closed(conn); }

  // The handshake is done: a slot and a Track stream for the socket, or a close saying why not.
  void Ready(mg_connection* conn) {
    auto* s = new Socket(conn);
    mg_set_user_connection_data(conn, s);
    bool over = false;
    bool stopping = false;
    {
      absl::MutexLock lock(&mu);
      stopping = shutting_down;
      over = stopping || static_cast<int>(sockets.size()) >= options.max_sockets;
      sockets.insert(s);
    }
    if (over) {
      s->refused = true;
      metrics->streams_refused++;
      if (stopping) {
        metrics->CountSocketClose("shutting_down");
        SendClose(s, kCloseGoingAway, "the server is shutting down");
      } else {
        metrics->CountSocketClose("socket_limit");
        SendClose(s, kCloseTryAgainLater,
                  absl::StrCat("no free WebSocket slot (at most ", options.max_sockets, " at once); try again later"));
      }
      return;
    }
    const absl::StatusOr<std::string> session = SessionOf(conn);
    if (!session.ok()) {
      s->refused = true;
      metrics->streams_refused++;
      metrics->CountRejection(kSessionField);
      metrics->CountSocketClose("session_query");
      SendFinalStatus(s, grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, std::string(session.status().message())));
      return;
    }
    if (!session->empty()) s->context.AddMetadata(kSessionHeader, *session);
    if (const std::string token = TokenOf(conn); PlausibleToken(token)) {
      s->context.AddMetadata("authorization", absl::StrCat("Bearer ", token));
    }
    s->stream = stub->Track(&s->context);
    s->writer = std::thread([s] { WriteRequests(s); });
    s->reader = std::thread([s] { ReadResponses(s); });
  }

  // One frame from the browser: fragments gathered, each whole message a TrackRequest.
  bool Data(mg_connection* conn, int bits, const char* data, size_t size) {
    auto* s = static_cast<Socket*>(mg_get_user_connection_data(conn));
    const int opcode = bits & 0x0f;
    const bool last = (bits & 0x80) != 0;
    if (s == nullptr || s->refused || opcode == MG_WEBSOCKET_OPCODE_CONNECTION_CLOSE) return false;
    if (opcode == MG_WEBSOCKET_OPCODE_PING || opcode == MG_WEBSOCKET_OPCODE_PONG) return true;
    if (opcode == MG_WEBSOCKET_OPCODE_TEXT) {
      metrics->CountSocketClose("text_message");
      SendClose(s, kCloseUnsupportedData, "messages must be binary: one serialized marrt.v1.TrackRequest each");
      return false;
    }
    if (opcode == MG_WEBSOCKET_OPCODE_BINARY) {
      s->pending.clear();
      s->in_message = true;
    } else if (opcode != MG_WEBSOCKET_OPCODE_CONTINUATION || !s->in_message) {
      metrics->CountSocketClose("unexpected_opcode");
      SendClose(s, kCloseProtocolError, absl::StrCat("unexpected WebSocket opcode ", opcode));
      return false;
    }
    if (s->pending.size() + size > options.max_message_bytes) {
      metrics->CountSocketClose("message_too_big");
      SendClose(s, kCloseTooBig, absl::StrCat("a message above the limit of ", options.max_message_bytes, " bytes"));
      return false;
    }
    s->pending.append(data, size);
    if (!last) return true;
    s->in_message = false;
    v1::TrackRequest request;
    if (!request.ParseFromString(s->pending)) {
      metrics->CountSocketClose("not_a_track_request");
      SendClose(s, kCloseInvalidPayload, "a binary message that is not a serialized marrt.v1.TrackRequest");
      return false;
    }
    s->pending.clear();
    absl::MutexLock lock(&s->queue_mu);
    s->queue_mu.Await(absl::Condition(
        +[](Socket* socket) ABSL_EXCLUSIVE_LOCKS_REQUIRED(socket->queue_mu) {
          return socket->queue.size() < Socket::kMaxQueued || socket->queue_done;
        },
        s));
    // After the stream's end the reader sends its status and closes; later requests go nowhere.
    if (!s->queue_done) s->queue.push_back(std::move(request));
    return true;
  }

  // The requests, in order, to the Track stream, until it or the socket ends.
  static void WriteRequests(Socket* s) {
    for (;;) {
      v1::TrackRequest request;
      {
        absl::MutexLock lock(&s->queue_mu);
        s->queue_mu.Await(absl::Condition(
            +[](Socket* socket) ABSL_EXCLUSIVE_LOCKS_REQUIRED(socket->queue_mu) {
              return !socket->queue.empty() || socket->queue_done;
            },
            s));
        if (s->queue.empty()) return;
        request = std::move(s->queue.front());
        s->queue.pop_front();
      }
      absl::MutexLock lock(&s->stream_mu);
      if (!s->stream->Write(request)) break;  // the stream has ended: the reader says how
    }
    s->EndQueue();
  }

  // The responses, each one binary message; then the final status as text, and the close.
  static void ReadResponses(Socket* s) {
    v1::TrackResponse response;
    std::string bytes;
    while (s->stream->Read(&response)) {
      bytes.clear();
      response.SerializeToString(&bytes);
      Send(s, MG_WEBSOCKET_OPCODE_BINARY, bytes.data(), bytes.size());
    }
    s->EndQueue();
    grpc::Status status;
    {
      absl::MutexLock lock(&s->stream_mu);
      status = s->stream->Finish();
    }
    SendFinalStatus(s, status);
  }

  // civetweb is done with the socket: its stream is cancelled (a vanished browser), its reader
  // joined, its slot freed.
  void Closed(const mg_connection* conn) {
    auto* s = static_cast<Socket*>(mg_get_user_connection_data(conn));
    if (s == nullptr) return;
    {
      absl::MutexLock lock(&s->mu);
      s->closed = true;
    }
    s->EndQueue();
    if (s->stream) s->context.TryCancel();
    if (s->writer.joinable()) s->writer.join();
    if (s->reader.joinable()) s->reader.join();
    {
      absl::MutexLock lock(&mu);
      sockets.erase(s);
    }
    delete s;
  }

  void Shutdown() {
    std::vector<Socket*> open;
    {
      absl::MutexLock lock(&mu);
      if (shutting_down) return;
      shutting_down = true;
      open.assign(sockets.begin(), sockets.end());
      // Each close below reaches Closed() only on the socket's own worker thread, which waits for
      // this lock first: the pointers stay valid while it is held.
      for (Socket* s : open) {
        SendClose(s, kCloseGoingAway, "the server is shutting down");
        if (s->stream) s->context.TryCancel();
      }
    }
  }
};

WebSocketGateway::WebSocketGateway(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

WebSocketGateway::~WebSocketGateway() {
  Shutdown();
  if (impl_->context != nullptr) mg_stop(impl_->context);
}

int WebSocketGateway::port() const { return impl_->port; }

void WebSocketGateway::Shutdown() { impl_->Shutdown(); }

absl::StatusOr<std::unique_ptr<WebSocketGateway>> WebSocketGateway::Start(const WebSocketGatewayOptions& options,
                                                                          std::shared_ptr<grpc::Channel> channel,
                                                                          ServiceMetrics* metrics) {
  if (absl::Status st = options.Check(); !st.ok()) return st;
  if (metrics == nullptr) return absl::InvalidArgumentError("WebSocketGateway::Start: no metrics");
  if (options.tls()) {
    // Before civetweb's own dlopen("libcrypto.so") / dlopen("libssl.so"): see civetweb_openssl3/.
    for (const char* name : {"libmarrt_civetweb_crypto.so", "libmarrt_civetweb_ssl.so"}) {
      const std::string path = absl::StrCat(options.tls_compat_dir, "/", name);
      if (dlopen(path.c_str(), RTLD_NOW | RTLD_GLOBAL) == nullptr) {
        return absl::FailedPreconditionError(
            absl::StrCat("--http-listen with TLS needs ", path, " (built with marrt-server): ", dlerror()));
      }
    }
  }
  // Reference-counted; OpenSSL is loaded only for a gateway that serves TLS (after the shims).
  const unsigned features =
      mg_init_library(MG_FEATURES_WEBSOCKET | MG_FEATURES_FILES | (options.tls() ? unsigned{MG_FEATURES_TLS} : 0u));
  if ((features & MG_FEATURES_WEBSOCKET) == 0) {
    return absl::FailedPreconditionError("this civetweb was built without WebSocket support");
  }
  if (options.tls() && (features & MG_FEATURES_TLS) == 0) {
    return absl::FailedPreconditionError(
        "civetweb could not load OpenSSL for --http-listen with TLS (libssl.so.3 and libcrypto.so.3)");
  }
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  impl->metrics = metrics;
  impl->stub = v1::MarrtService::NewStub(std::move(channel));
  // One worker per open socket, a few more for the page's files; no CGI, no server-side
  // includes, no directory listings: only the files under the root are served, as they are.
  const std::string threads = absl::StrCat(options.max_sockets + 4);
  const std::string listening = options.tls() ? absl::StrCat(options.listen, "s") : options.listen;  // s: TLS
  std::vector<const char*> config = {"listening_ports",
                                     listening.c_str(),
                                     "num_threads",
                                     threads.c_str(),
                                     "cgi_pattern",
                                     "",
                                     "ssi_pattern",
                                     "",
                                     "enable_directory_listing",
                                     "no",
                                     "extra_mime_types",
                                     ".mjs=text/javascript,.wasm=application/wasm,.proto=text/plain",
                                     "enable_websocket_ping_pong",
                                     "no"};
  if (!options.document_root.empty()) {
    config.push_back("document_root");
    config.push_back(options.document_root.c_str());
  }
  config.push_back(nullptr);
  mg_callbacks callbacks{};
  if (options.tls()) callbacks.init_ssl = &Impl::InitSsl;
  mg_init_data init{&callbacks, impl.get(), config.data()};
  unsigned error_code = 0;
  char error_text[256] = "";
  mg_error_data error{&error_code, error_text, sizeof(error_text)};
  impl->context = mg_start2(&init, &error);
  if (impl->context == nullptr) {
    return absl::UnavailableError(absl::StrCat("--http-listen ", options.listen, ": ", error_text));
  }
  mg_set_websocket_handler_with_subprotocols(impl->context, kTrackPath, &impl->subprotocols, &Impl::OnConnect,
                                             &Impl::OnReady, &Impl::OnData, &Impl::OnClose, impl.get());
  mg_server_port ports[4];
  const int n = mg_get_server_ports(impl->context, 4, ports);
  if (n > 0) impl->port = ports[0].port;
  std::unique_ptr<WebSocketGateway> gateway(new WebSocketGateway(std::move(impl)));
  if (n <= 0) return absl::UnavailableError(absl::StrCat("--http-listen ", options.listen, ": no port bound"));
  return gateway;
}

}  // namespace marrt
