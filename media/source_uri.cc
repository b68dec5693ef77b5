#include "media/source_uri.h"

#include <cctype>
#include <filesystem>
#include <system_error>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"

namespace marrt {
namespace {

absl::Status BadUri(const std::string& uri, const std::string& why) {
  return absl::InvalidArgumentError(absl::StrCat("source '", uri, "': ", why));
}

bool IsPatternNick(absl::string_view s) {
  if (s.empty()) return false;
  for (char c : s) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-') return false;
  }
  return true;
}

absl::Status ParseTestPattern(const std::string& uri, absl::string_view params, TestPatternSpec& spec) {
  if (params.empty()) return absl::OkStatus();
  for (absl::string_view item : absl::StrSplit(params, ',')) {
    const std::vector<absl::string_view> kv = absl::StrSplit(item, absl::MaxSplits('=', 1));
    if (kv.size() != 2) return BadUri(uri, absl::StrCat("testsrc parameter '", item, "' is not key=value"));
    const absl::string_view key = kv[0], value = kv[1];
    int number = 0;
    const bool is_number = absl::SimpleAtoi(value, &number);
    if (key == "pattern") {
      if (!IsPatternNick(value))
        return BadUri(uri, absl::StrCat("testsrc pattern '", value, "' is not a pattern name"));
      spec.pattern = std::string(value);
    } else if (key == "live") {
      if (value != "true" && value != "false") return BadUri(uri, "testsrc live must be true or false");
      spec.live = value == "true";
    } else if (key == "width" || key == "height" || key == "fps") {
      if (!is_number || number < 1 || number > 16384) {
        return BadUri(uri, absl::StrCat("testsrc ", key, " must be an integer in [1, 16384]"));
      }
      (key == "width" ? spec.width : key == "height" ? spec.height : spec.fps) = number;
    } else if (key == "num-buffers") {
      if (!is_number || number < -1) return BadUri(uri, "testsrc num-buffers must be an integer >= -1");
      spec.num_buffers = number;
    } else {
      return BadUri(uri, absl::StrCat("unknown testsrc parameter '", key,
                                      "' (known: pattern, width, height, fps, num-buffers, live)"));
    }
  }
  return absl::OkStatus();
}

}  // namespace

bool HasSourceUriScheme(absl::string_view spec) {
  for (absl::string_view scheme : {"v4l2:", "rtsp:", "file:", "http:", "https:", "testsrc:", "gst:"}) {
    if (absl::StartsWith(spec, scheme)) return true;
  }
  return false;
}

absl::StatusOr<SourceUri> ParseSourceUri(const std::string& uri) {
  SourceUri out;
  out.uri = uri;
  for (char c : uri) {
    if (std::iscntrl(static_cast<unsigned char>(c))) return BadUri(uri, "contains a control character");
  }
  absl::string_view rest(uri);
  if (absl::ConsumePrefix(&rest, "v4l2://")) {
    if (!absl::StartsWith(rest, "/dev/") || rest.size() <= 5) return BadUri(uri, "expected v4l2:///dev/videoN");
    out.kind = SourceKind::kV4l2;
    out.location = std::string(rest);
    out.live = true;
  } else if (absl::StartsWith(rest, "rtsp://")) {
    if (rest.size() <= 7) return BadUri(uri, "expected rtsp://host[:port]/path");
    out.kind = SourceKind::kRtsp;
    out.location = uri;
    out.live = true;
  } else if (absl::ConsumePrefix(&rest, "file://")) {
    if (!absl::StartsWith(rest, "/")) return BadUri(uri, "expected file:///absolute/path");
    std::error_code ec;
    if (!std::filesystem::is_regular_file(std::filesystem::path(std::string(rest)), ec)) {
      return absl::NotFoundError(absl::StrCat("source '", uri, "': no such file"));
    }
    out.kind = SourceKind::kFile;
    out.location = uri;
  } else if (absl::StartsWith(rest, "http://") || absl::StartsWith(rest, "https://")) {
    out.kind = SourceKind::kHttp;
    out.location = uri;
  } else if (absl::ConsumePrefix(&rest, "testsrc:")) {
    out.kind = SourceKind::kTestPattern;
    if (absl::Status s = ParseTestPattern(uri, rest, out.test); !s.ok()) return s;
    out.live = out.test.live;
  } else if (absl::ConsumePrefix(&rest, "gst:")) {
    if (absl::StripAsciiWhitespace(rest).empty()) return BadUri(uri, "empty pipeline description");
    out.kind = SourceKind::kPipeline;
    out.location = std::string(rest);
  } else {
    return BadUri(uri, "unknown scheme (known: v4l2://, rtsp://, file://, http(s)://, testsrc:, gst:)");
  }
  return out;
}

}  // namespace marrt
