// Which sources a remote caller may make the server open through Ingest (FraGra, thesis 4.2.1,
// as a network service). Closed by default: only network sources (rtsp, http, https); `v4l2`
// and `testsrc` only when listed; `file` only when listed and only under a root folder (the path
// resolved, `..` and symlinks out of it refused); `gst` pipelines only when listed and then built
// only from an element allow-list (no sink but the appsink). A refusal is PERMISSION_DENIED
// naming the scheme, the path or the element. Checked before anything is opened or created.
// Complexity: O(length of the URI) plus one path resolution for file:.
#pragma once

#include <set>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace marrt {

struct SourcePolicyOptions {
  // Schemes a caller may use: any of v4l2, rtsp, file, http, https, testsrc, gst.
  std::set<std::string> allowed_schemes = {"rtsp", "http", "https"};
  // file: sources must resolve to a regular file under this folder; empty refuses every file:.
  std::string file_root;
  // GStreamer element factories a gst: pipeline may use, checked on the built pipeline (the
  // elements the server appends itself are exempt); sinks added while it runs (but an appsink)
  // are refused too.
  std::set<std::string> gst_elements = DefaultGstElements();

  static std::set<std::string> DefaultGstElements();
  // "rtsp,http,https" -> the set; unknown scheme names are an error naming them.
  static absl::StatusOr<std::set<std::string>> ParseSchemes(const std::string& csv);
  absl::Status Check() const;
};

class SourcePolicy {
 public:
  // The default policy: network sources only (rtsp, http, https), no file, no gst.
  SourcePolicy() = default;
  // Every scheme and any file or element: for local callers (marrt-client --source).
  static SourcePolicy AllowAll();
  static absl::StatusOr<SourcePolicy> Create(SourcePolicyOptions options);

  // The URI to open (a file: path with its links resolved), or PERMISSION_DENIED (NOT_FOUND for
  // a file under the root that does not exist).
  absl::StatusOr<std::string> Resolve(const std::string& uri) const;
  // Whether a gst: pipeline may hold an element made by `factory` (always true for AllowAll).
  bool AllowsElement(const std::string& factory) const;
  bool restricts_elements() const { return !allow_all_; }
  const SourcePolicyOptions& options() const { return options_; }

 private:
  bool allow_all_ = false;
  SourcePolicyOptions options_;
  std::string canonical_root_;  // file_root resolved, "" when none
  std::string given_root_;      // file_root as written (absolute, normalised): a path may name it
};

}  // namespace marrt
