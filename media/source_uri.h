// Pre-processor input (thesis 4.2.1, FraGra, server-opened sources): the source URIs the server
// accepts, parsed into what the GStreamer pipeline needs. Parsing is pure (no GStreamer) so a bad
// URI is rejected before any element is created. The accepted schemes:
//   v4l2:///dev/videoN          a V4L2 camera (v4l2src)                          live
//   rtsp://host[:port]/path     an RTSP stream (rtspsrc, low latency)             live
//   file:///abs/path            a media file (uridecodebin)                       finite
//   http://… , https://…        a media file or stream over HTTP (uridecodebin)   finite
//   testsrc:[k=v[,k=v]…]        videotestsrc; keys pattern, width, height, fps,
//                               num-buffers, live (default live=true)             live unless live=false
//   gst:<pipeline description>  a raw gst-launch description; liveness is detected when it starts
// Complexity: O(length of the URI).
#pragma once

#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace marrt {

enum class SourceKind { kV4l2, kRtsp, kFile, kHttp, kTestPattern, kPipeline };

// videotestsrc settings of a `testsrc:` URI.
struct TestPatternSpec {
  std::string pattern = "smpte";  // a videotestsrc pattern nick (letters, digits, '-')
  int width = 640;
  int height = 480;
  int fps = 30;
  int num_buffers = -1;  // -1: endless
  bool live = true;
};

struct SourceUri {
  std::string uri;  // as given, for error messages
  SourceKind kind = SourceKind::kTestPattern;
  // v4l2: the device path; rtsp/file/http: the URI itself; gst: the pipeline description.
  std::string location;
  TestPatternSpec test;  // testsrc only
  // Known from the scheme; a gst: pipeline is marked finite here and re-classified at start.
  bool live = false;
};

// Whether `spec` starts with one of the schemes above (v4l2:, rtsp:, file:, http:, https:,
// testsrc:, gst:), however malformed the rest: for callers that also take plain paths
// (marrt-client --source) to tell a source URI from a file name. ParseSourceUri judges the rest.
bool HasSourceUriScheme(absl::string_view spec);

// Parses and validates `uri`; every error names the URI. A file: URI must name an existing
// regular file (NotFound otherwise); a v4l2: URI must name a path under /dev.
absl::StatusOr<SourceUri> ParseSourceUri(const std::string& uri);

}  // namespace marrt
