#include "media/source_policy.h"

#include <filesystem>
#include <optional>
#include <system_error>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"

namespace marrt {
namespace {

namespace fs = std::filesystem;

const std::set<std::string>& KnownSchemes() {
  static const std::set<std::string> known = {"v4l2", "rtsp", "file", "http", "https", "testsrc", "gst"};
  return known;
}

// The scheme of a source URI ("rtsp" of rtsp://…, "gst" of gst:…), or "" when it has none.
std::string SchemeOf(const std::string& uri) {
  const size_t colon = uri.find(':');
  if (colon == std::string::npos || colon == 0) return "";
  return uri.substr(0, colon);
}

bool IsUnder(const fs::path& path, const fs::path& root) {
  auto p = path.begin();
  for (auto r = root.begin(); r != root.end(); ++r, ++p) {
    if (r->empty()) continue;  // a trailing separator
    if (p == path.end() || *p != *r) return false;
  }
  return true;
}

// The path of a file: URI with its %XX escapes decoded (what GStreamer will open); nullopt for a
// malformed escape or one that decodes to a control character.
std::optional<std::string> DecodePath(absl::string_view path) {
  std::string out;
  for (size_t i = 0; i < path.size(); ++i) {
    if (path[i] != '%') {
      out += path[i];
      continue;
    }
    int value = 0;
    if (i + 2 >= path.size() || !absl::SimpleHexAtoi(path.substr(i + 1, 2), &value) || value < 0x20 || value == 0x7f) {
      return std::nullopt;
    }
    out += static_cast<char>(value);
    i += 2;
  }
  return out;
}

// `path` as a file: URI, every byte but the unreserved ones and '/' escaped.
std::string FileUri(const std::string& path) {
  std::string out = "file://";
  for (unsigned char c : path) {
    if (absl::ascii_isalnum(c) || c == '-' || c == '.' || c == '_' || c == '~' || c == '/') {
      out += static_cast<char>(c);
    } else {
      absl::StrAppend(&out, "%", absl::Hex(c, absl::kZeroPad2));
    }
  }
  return out;
}

absl::Status Denied(const std::string& uri, const std::string& why) {
  return absl::PermissionDeniedError(absl::StrCat("source '", uri, "': ", why));
}

}  // namespace

std::set<std::string> SourcePolicyOptions::DefaultGstElements() {
  // Test sources, conversions, queues, depayloaders, parsers and decoders: nothing that reads or
  // writes files, opens devices or sockets, or runs other code.
  // No queue (its limits are the caller's to lift), no videoscale (it would let a huge frame be
  // made upstream of the server's size limit), no network source (rtsp: has its own scheme).
  return {"videotestsrc", "capsfilter",  "videoconvert", "videorate",    "videoflip",    "identity",
          "jpegdec",      "pngdec",      "decodebin",    "h264parse",    "h265parse",    "avdec_h264",
          "avdec_h265",   "openh264dec", "rtph264depay", "rtph265depay", "rtpjpegdepay", "appsink"};
}

absl::StatusOr<std::set<std::string>> SourcePolicyOptions::ParseSchemes(const std::string& csv) {
  std::set<std::string> schemes;
  for (absl::string_view item : absl::StrSplit(csv, ',', absl::SkipWhitespace())) {
    const std::string scheme(absl::StripAsciiWhitespace(item));
    if (KnownSchemes().count(scheme) == 0) {
      return absl::InvalidArgumentError(absl::StrCat("--ingest-allow: unknown scheme '", scheme,
                                                     "' (known: ", absl::StrJoin(KnownSchemes(), ","), ")"));
    }
    schemes.insert(scheme);
  }
  return schemes;
}

absl::Status SourcePolicyOptions::Check() const {
  for (const std::string& s : allowed_schemes) {
    if (KnownSchemes().count(s) == 0)
      return absl::InvalidArgumentError(absl::StrCat("--ingest-allow: unknown scheme '", s, "'"));
  }
  if (allowed_schemes.count("file") != 0 && file_root.empty()) {
    return absl::InvalidArgumentError("--ingest-allow lists file but --ingest-root is not set");
  }
  return absl::OkStatus();
}

SourcePolicy SourcePolicy::AllowAll() {
  SourcePolicy policy;
  policy.allow_all_ = true;
  return policy;
}

absl::StatusOr<SourcePolicy> SourcePolicy::Create(SourcePolicyOptions options) {
  if (absl::Status s = options.Check(); !s.ok()) return s;
  SourcePolicy policy;
  policy.options_ = std::move(options);
  if (!policy.options_.file_root.empty()) {
    std::error_code ec;
    const fs::path root = fs::canonical(policy.options_.file_root, ec);
    if (ec || !fs::is_directory(root, ec)) {
      return absl::InvalidArgumentError(
          absl::StrCat("--ingest-root '", policy.options_.file_root, "' is not an existing folder"));
    }
    policy.canonical_root_ = root.string();
    policy.given_root_ = fs::absolute(policy.options_.file_root, ec).lexically_normal().string();
  }
  return policy;
}

absl::StatusOr<std::string> SourcePolicy::Resolve(const std::string& uri) const {
  if (allow_all_) return uri;
  const std::string scheme = SchemeOf(uri);
  if (options_.allowed_schemes.count(scheme) == 0) {
    return Denied(uri, absl::StrCat("the scheme '", scheme.empty() ? "(none)" : scheme,
                                    "' is not allowed on this server (--ingest-allow ",
                                    absl::StrJoin(options_.allowed_schemes, ","), ")"));
  }
  if (scheme != "file") return uri;
  absl::string_view rest(uri);
  if (!absl::ConsumePrefix(&rest, "file://") || !absl::StartsWith(rest, "/")) {
    return absl::InvalidArgumentError(absl::StrCat("source '", uri, "': expected file:///absolute/path"));
  }
  const std::optional<std::string> decoded = DecodePath(rest);
  if (!decoded) return absl::InvalidArgumentError(absl::StrCat("source '", uri, "': a malformed %-escape in the path"));
  // Judged by the path as written first (so nothing outside the root is even looked at), then by
  // the path with every symlink resolved.
  const fs::path root(canonical_root_);
  const fs::path lexical = fs::path(*decoded).lexically_normal();
  if (!IsUnder(lexical, root) && !IsUnder(lexical, fs::path(given_root_))) {
    return Denied(uri, absl::StrCat("the path is outside --ingest-root ", canonical_root_));
  }
  std::error_code ec;
  const fs::path resolved = fs::canonical(lexical, ec);
  if (ec) return absl::NotFoundError(absl::StrCat("source '", uri, "': no such file"));
  if (!IsUnder(resolved, root)) {
    return Denied(uri, absl::StrCat("the path leads outside --ingest-root ", canonical_root_, " (through a link)"));
  }
  if (!fs::is_regular_file(resolved, ec))
    return absl::NotFoundError(absl::StrCat("source '", uri, "': not a regular file"));
  return FileUri(resolved.string());
}

bool SourcePolicy::AllowsElement(const std::string& factory) const {
  return allow_all_ || options_.gst_elements.count(factory) != 0;
}

}  // namespace marrt
