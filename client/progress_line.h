// The client's progress line: on a terminal it rewrites itself twice a second; in a log it is a
// plain line every few seconds. Frame errors are always printed, on their own line.
#pragma once

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <string>

#include "marrt/v1/marrt.pb.h"
#include "server/core/util/timing.h"

namespace marrt::client {

class ProgressLine {
 public:
  ProgressLine(int total_frames, bool quiet) : total_(total_frames), quiet_(quiet), tty_(isatty(STDERR_FILENO) == 1) {}

  // `answered`: frame responses so far, this one included.
  void Update(const v1::TrackResponse& r, int answered) {
    if (r.has_error() && !r.error().message().empty()) {
      std::fprintf(stderr, "%sframe %llu: %s: %s\n", tty_ && printed_ ? "\n" : "",
                   static_cast<unsigned long long>(r.frame_index()), r.error().field().c_str(),
                   r.error().message().c_str());
    }
    if (quiet_ || r.state() == v1::TRACKING_STATE_UNSPECIFIED) return;
    const double now = clock_.ElapsedSeconds();
    if (now - last_print_ < (tty_ ? 0.5 : 3.0) && answered != total_) return;
    last_print_ = now;
    printed_ = true;
    const auto& c = r.counts();
    std::fprintf(stderr, "%s[%4d/%d] %-13s features %4u inliers %4u map %5u  %5.1f fps%s", tty_ ? "\r" : "", answered,
                 total_, v1::TrackingState_Name(r.state()).substr(15).c_str(), c.features(), c.inliers(),
                 c.map_points(), answered / std::max(now, 1e-6), tty_ ? "   " : "\n");
  }

  void Done() {
    if (printed_ && tty_) std::fprintf(stderr, "\n");
  }

 private:
  const int total_;
  const bool quiet_;
  const bool tty_;
  bool printed_ = false;
  double last_print_ = -1.0;
  Stopwatch clock_;
};

}  // namespace marrt::client
