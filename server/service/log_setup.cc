#include "server/service/log_setup.h"

#include <cctype>
#include <cstdio>
#include <mutex>
#include <vector>

#include <glog/logging.h>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"

namespace marrt {
namespace {

std::string JsonString(absl::string_view s) {
  std::string out = "\"";
  for (char c : s) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          absl::StrAppend(&out, "\\u00", absl::Hex(static_cast<unsigned char>(c), absl::kZeroPad2));
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

bool IsKey(absl::string_view key) {
  if (key.empty() || key.size() > 32) return false;
  for (char c : key) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_')) return false;
  }
  return key != "ts" && key != "level" && key != "source" && key != "msg";
}

class JsonSink final : public google::LogSink {
 public:
  void send(google::LogSeverity severity, const char* /*full_filename*/, const char* base_filename, int line,
            const google::LogMessageTime& time, const char* message, size_t message_len) override {
    static constexpr const char* kLevels[] = {"info", "warning", "error", "fatal"};
    const std::string ts = absl::StrFormat("%04d-%02d-%02dT%02d:%02d:%02d.%06dZ", time.year() + 1900, time.month() + 1,
                                           time.day(), time.hour(), time.min(), time.sec(), time.usec());
    const std::string out = JsonLogLine(kLevels[severity < 4 ? severity : 3], ts,
                                        absl::StrCat(base_filename, ":", line), std::string(message, message_len)) +
                            "\n";
    std::lock_guard<std::mutex> lock(mu_);
    std::fwrite(out.data(), 1, out.size(), stderr);
    std::fflush(stderr);
  }

 private:
  std::mutex mu_;
};

}  // namespace

std::string JsonLogLine(const char* level, const std::string& timestamp, const std::string& source,
                        const std::string& message) {
  std::string out = absl::StrCat("{\"ts\":", JsonString(timestamp), ",\"level\":", JsonString(level),
                                 ",\"source\":", JsonString(source));
  for (absl::string_view word : absl::StrSplit(message, ' ')) {
    const size_t eq = word.find('=');
    if (eq == absl::string_view::npos || !IsKey(word.substr(0, eq))) break;
    absl::StrAppend(&out, ",", JsonString(word.substr(0, eq)), ":", JsonString(word.substr(eq + 1)));
  }
  return absl::StrCat(out, ",\"msg\":", JsonString(message), "}");
}

absl::Status SetUpLogging(const std::string& level, const std::string& format) {
  if (level == "debug") {
    FLAGS_minloglevel = google::GLOG_INFO;
    FLAGS_v = 1;
  } else if (level == "info") {
    FLAGS_minloglevel = google::GLOG_INFO;
  } else if (level == "warning") {
    FLAGS_minloglevel = google::GLOG_WARNING;
  } else if (level == "error") {
    FLAGS_minloglevel = google::GLOG_ERROR;
  } else {
    return absl::InvalidArgumentError(absl::StrCat("--log-level: '", level, "' is not debug, info, warning or error"));
  }
  if (format == "text") {
    FLAGS_logtostderr = true;
    return absl::OkStatus();
  }
  if (format != "json")
    return absl::InvalidArgumentError(absl::StrCat("--log-format: '", format, "' is not text or json"));
  // glog writes nothing itself (no stderr, no files); the sink writes every line.
  FLAGS_logtostderr = false;
  FLAGS_alsologtostderr = false;
  FLAGS_stderrthreshold = google::NUM_SEVERITIES;
  for (int severity = 0; severity < google::NUM_SEVERITIES; ++severity) google::SetLogDestination(severity, "");
  static JsonSink* sink = new JsonSink();
  google::AddLogSink(sink);
  return absl::OkStatus();
}

}  // namespace marrt
