#include "tests/media/loopback_http_server.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <optional>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"

namespace marrt::testing {
namespace {

constexpr size_t kMaxHeaderBytes = 16 * 1024;

void SetTimeouts(int fd, double seconds) {
  timeval tv;
  tv.tv_sec = static_cast<time_t>(seconds);
  tv.tv_usec = static_cast<suseconds_t>((seconds - static_cast<double>(tv.tv_sec)) * 1e6);
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
  setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof(tv));
}

// Sends all of `data`; false when the peer went away or a write timed out.
bool SendAll(int fd, const char* data, size_t size, const std::atomic<bool>& stop) {
  while (size > 0 && !stop.load()) {
    const ssize_t n = send(fd, data, std::min<size_t>(size, 64 * 1024), MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    data += n;
    size -= static_cast<size_t>(n);
  }
  return size == 0;
}

// The request head (up to the blank line), or nullopt on close, timeout or an oversized head.
std::optional<std::string> ReadHead(int fd) {
  std::string head;
  char buffer[2048];
  while (!absl::StrContains(head, "\r\n\r\n")) {
    if (head.size() > kMaxHeaderBytes) return std::nullopt;
    const ssize_t n = recv(fd, buffer, sizeof(buffer), 0);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return std::nullopt;
    head.append(buffer, static_cast<size_t>(n));
  }
  return head.substr(0, head.find("\r\n\r\n"));
}

struct ByteRange {
  size_t first = 0, last = 0;  // inclusive
};

// `bytes=a-b`, `bytes=a-` or `bytes=-n` against a body of `size` bytes; nullopt when unsatisfiable
// or malformed (one range only).
std::optional<ByteRange> ParseRange(absl::string_view header, size_t size) {
  absl::string_view spec = absl::StripAsciiWhitespace(header);
  if (!absl::ConsumePrefix(&spec, "bytes=") || absl::StrContains(spec, ',') || size == 0) return std::nullopt;
  const std::vector<absl::string_view> ends = absl::StrSplit(spec, absl::MaxSplits('-', 1));
  if (ends.size() != 2) return std::nullopt;
  uint64_t a = 0, b = 0;
  if (ends[0].empty()) {  // the last n bytes
    if (!absl::SimpleAtoi(ends[1], &b) || b == 0) return std::nullopt;
    return ByteRange{size - std::min<size_t>(b, size), size - 1};
  }
  if (!absl::SimpleAtoi(ends[0], &a) || a >= size) return std::nullopt;
  if (ends[1].empty()) return ByteRange{a, size - 1};
  if (!absl::SimpleAtoi(ends[1], &b) || b < a) return std::nullopt;
  return ByteRange{a, std::min<size_t>(b, size - 1)};
}

}  // namespace

absl::StatusOr<std::unique_ptr<LoopbackHttpServer>> LoopbackHttpServer::Start(
    std::string body, const LoopbackHttpServerOptions& options) {
  const int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return absl::InternalError(absl::StrCat("socket: ", std::strerror(errno)));
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  socklen_t len = sizeof(addr);
  if (bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0 || listen(fd, 16) != 0 ||
      getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) != 0) {
    const std::string why = std::strerror(errno);
    close(fd);
    return absl::InternalError(absl::StrCat("cannot listen on 127.0.0.1: ", why));
  }
  return std::unique_ptr<LoopbackHttpServer>(
      new LoopbackHttpServer(std::move(body), options, fd, ntohs(addr.sin_port)));
}

LoopbackHttpServer::LoopbackHttpServer(std::string body, const LoopbackHttpServerOptions& options, int listen_fd,
                                       int port)
    : body_(std::move(body)), options_(options), listen_fd_(listen_fd), port_(port) {
  acceptor_ = std::thread([this] { AcceptLoop(); });
}

LoopbackHttpServer::~LoopbackHttpServer() { Stop(); }

std::string LoopbackHttpServer::Url(const std::string& path) const {
  return absl::StrCat("http://127.0.0.1:", port_, path.empty() ? options_.path : path);
}

std::vector<HttpRequestRecord> LoopbackHttpServer::requests() const {
  absl::MutexLock lock(&mu_);
  return requests_;
}

void LoopbackHttpServer::Stop() {
  stop_.store(true);
  if (acceptor_.joinable()) acceptor_.join();
  std::vector<std::thread> threads;
  {
    absl::MutexLock lock(&mu_);
    for (int fd : open_fds_) shutdown(fd, SHUT_RDWR);
    threads.swap(connections_);
  }
  for (std::thread& t : threads) t.join();
}

void LoopbackHttpServer::AcceptLoop() {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(options_.lifetime_s);
  int accepted = 0;
  while (!stop_.load() && std::chrono::steady_clock::now() < deadline) {
    pollfd p{listen_fd_, POLLIN, 0};
    if (poll(&p, 1, 50) <= 0 || (p.revents & POLLIN) == 0) continue;
    const int fd = accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC);
    if (fd < 0) continue;
    if (++accepted > options_.max_connections) {
      close(fd);
      continue;
    }
    SetTimeouts(fd, options_.io_timeout_s);
    absl::MutexLock lock(&mu_);
    open_fds_.push_back(fd);
    connections_.emplace_back([this, fd] { Serve(fd); });
  }
  close(listen_fd_);
  listen_fd_ = -1;
}

void LoopbackHttpServer::Serve(int fd) {
  HttpRequestRecord record;
  if (std::optional<std::string> head = ReadHead(fd); head.has_value()) {
    const std::vector<std::string> lines = absl::StrSplit(*head, "\r\n");
    const std::vector<std::string> request_line = absl::StrSplit(lines[0], ' ');
    if (request_line.size() == 3) {
      record.method = request_line[0];
      record.target = request_line[1];
    }
    for (size_t i = 1; i < lines.size(); ++i) {
      const size_t colon = lines[i].find(':');
      if (colon == std::string::npos) continue;
      if (absl::AsciiStrToLower(lines[i].substr(0, colon)) == "range") {
        record.range = std::string(absl::StripAsciiWhitespace(lines[i].substr(colon + 1)));
      }
    }
    std::string headers;
    size_t first = 0, count = 0;
    if (record.method != "GET" && record.method != "HEAD") {
      record.status = 405;
      headers = "Allow: GET, HEAD\r\nContent-Length: 0\r\n";
    } else if (record.target != options_.path) {
      record.status = 404;
      headers = "Content-Type: text/plain\r\nContent-Length: 10\r\n";
    } else if (!record.range.empty()) {
      if (std::optional<ByteRange> range = ParseRange(record.range, body_.size()); range.has_value()) {
        record.status = 206;
        first = range->first;
        count = range->last - range->first + 1;
        headers =
            absl::StrCat("Content-Type: ", options_.content_type, "\r\nAccept-Ranges: bytes\r\nContent-Range: bytes ",
                         range->first, "-", range->last, "/", body_.size(), "\r\nContent-Length: ", count, "\r\n");
      } else {
        record.status = 416;
        headers = absl::StrCat("Content-Range: bytes */", body_.size(), "\r\nContent-Length: 0\r\n");
      }
    } else {
      record.status = 200;
      count = body_.size();
      headers = absl::StrCat("Content-Type: ", options_.content_type,
                             "\r\nAccept-Ranges: bytes\r\nContent-Length: ", count, "\r\n");
    }
    const char* reason = record.status == 200   ? "OK"
                         : record.status == 206 ? "Partial Content"
                         : record.status == 404 ? "Not Found"
                         : record.status == 405 ? "Method Not Allowed"
                                                : "Range Not Satisfiable";
    const std::string response_head =
        absl::StrCat("HTTP/1.1 ", record.status, " ", reason, "\r\n", headers, "Connection: close\r\n\r\n");
    if (SendAll(fd, response_head.data(), response_head.size(), stop_) && record.method == "GET") {
      if (record.status == 404) {
        SendAll(fd, "not found\n", 10, stop_);
      } else if (count > 0) {
        // In pieces, so a client that stops reading (a seek) ends the transfer early.
        size_t sent = 0;
        while (sent < count &&
               SendAll(fd, body_.data() + first + sent, std::min<size_t>(count - sent, 16 * 1024), stop_)) {
          sent += std::min<size_t>(count - sent, 16 * 1024);
        }
        record.body_bytes_sent = sent;
      }
    }
  }
  absl::MutexLock lock(&mu_);
  open_fds_.erase(std::remove(open_fds_.begin(), open_fds_.end(), fd), open_fds_.end());
  close(fd);
  if (!record.method.empty()) requests_.push_back(std::move(record));
}

}  // namespace marrt::testing
