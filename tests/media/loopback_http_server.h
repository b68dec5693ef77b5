// A small HTTP/1.1 file server on 127.0.0.1 for the ingest tests of http:// sources (thesis
// 4.2.1, FraGra: uridecodebin → souphttpsrc). It serves one body at one path, with
// Content-Length and Accept-Ranges; GET and HEAD; a `Range: bytes=a-b | a- | -n` request is
// answered 206 with Content-Range (416 when unsatisfiable); any other path is 404. Every response
// closes its connection (`Connection: close`), so a client that seeks opens a new one.
//
// Plain POSIX sockets: one thread accepts (polling, so it notices Stop()), one thread per
// connection. Bounded: every socket read and write times out after io_timeout_s, at most
// max_connections are served, and the server stops accepting by itself after lifetime_s.
// Stop() (and the destructor) unblock and join every thread.
#pragma once

#include <atomic>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"

namespace marrt::testing {

struct LoopbackHttpServerOptions {
  std::string path = "/clip.avi";  // the one path served
  std::string content_type = "video/x-msvideo";
  double io_timeout_s = 5.0;  // per socket read / write
  double lifetime_s = 60.0;   // no connection is accepted after this
  int max_connections = 64;   // later ones are closed unanswered
};

// One answered request, for tests to see what the client asked for.
struct HttpRequestRecord {
  std::string method;
  std::string target;
  std::string range;  // the Range header as sent, "" when none
  int status = 0;
  size_t body_bytes_sent = 0;
};

class LoopbackHttpServer {
 public:
  // Binds 127.0.0.1 on a free port and starts serving `body`.
  static absl::StatusOr<std::unique_ptr<LoopbackHttpServer>> Start(std::string body,
                                                                   const LoopbackHttpServerOptions& options = {});
  ~LoopbackHttpServer();
  LoopbackHttpServer(const LoopbackHttpServer&) = delete;
  LoopbackHttpServer& operator=(const LoopbackHttpServer&) = delete;

  int port() const { return port_; }
  // "http://127.0.0.1:PORT" + `path` (the served path by default).
  std::string Url(const std::string& path = "") const;
  std::vector<HttpRequestRecord> requests() const;
  void Stop();

 private:
  LoopbackHttpServer(std::string body, const LoopbackHttpServerOptions& options, int listen_fd, int port);
  void AcceptLoop();
  void Serve(int fd);

  const std::string body_;
  const LoopbackHttpServerOptions options_;
  int listen_fd_ = -1;
  int port_ = 0;
  std::atomic<bool> stop_{false};
  std::thread acceptor_;

  mutable absl::Mutex mu_;
  std::vector<std::thread> connections_ ABSL_GUARDED_BY(mu_);
  std::vector<int> open_fds_ ABSL_GUARDED_BY(mu_);  // shut down by Stop() to unblock their threads
  std::vector<HttpRequestRecord> requests_ ABSL_GUARDED_BY(mu_);
};

}  // namespace marrt::testing
