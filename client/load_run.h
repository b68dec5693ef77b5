// One step of marrt-load: N sessions streaming at once over real gRPC, each on its own
// connection, each sending a pre-encoded clip paced at a camera's rate, and what each got back —
// the service benchmark of issue 17. A session's first seconds (opening, two-view
// initialisation) are a warm-up and not measured; its poses are compared with the clip's ground
// truth, so a server that keeps its pace by tracking worse shows it.
#pragma once

#include <sys/types.h>

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "client/connection.h"
#include "client/encoded_clip.h"

namespace marrt::client {

struct LoadOptions {
  double fps = 30.0;      // each session's camera rate
  double seconds = 20.0;  // each session streams this long
  double warmup_s = 4.0;  // frames sent before this are not measured
  // Seconds between the sessions' starts (sessions arriving one after another, as admission
  // control sees them); 0: all at once, staggered by a fraction of a frame. With a ramp, every
  // session streams until the last one has streamed `seconds`, and the frames measured are those
  // sent while all run, from the last one's warm-up on.
  double ramp_s = 0.0;
  bool depth = false;      // outputs.depth in every session
  bool composite = false;  // outputs.composite (a cube on the scene) in every session
  ConnectionOptions connection;
  pid_t server_pid = 0;  // > 0: the server's CPU and memory from /proc
  // A step meets the target when every session got at least this many posed frames a second,
  // with the 99th percentile of their latency at most this.
  double target_posed_fps = 27.0;
  double target_p99_ms = 50.0;
  absl::Status Check() const;
  int frames() const { return static_cast<int>(seconds * fps); }
  int warmup_frames() const { return static_cast<int>(warmup_s * fps); }
};

// What one session sent and got. Counts but `sent`/`answered` are of the measured frames (those
// sent after the warm-up); `posed` is live poses (revised poses come later and do not count).
struct SessionLoad {
  std::string session_id;
  std::string error;     // the stream's failure, empty when it ended well
  bool refused = false;  // the server refused it (RESOURCE_EXHAUSTED: at capacity)
  int sent = 0;
  int answered = 0;
  int measured = 0;
  int posed = 0;
  int superseded = 0;
  int dropped_other = 0;  // dropped for another reason (blurred, no motion, rate limited)
  int lost = 0;
  int not_posed_other = 0;  // initialising, rejected
  int keyframes = 0;
  double posed_fps = 0.0;       // posed / the measured time
  double latency_p50_ms = 0.0;  // frame written → its answer read, posed frames measured
  double latency_p99_ms = 0.0;
  double ate_percent = 0.0;  // live poses of the whole stream after Sim(3), % of the path; NaN without truth
  std::map<std::string, std::vector<double>> stage_ms;  // per stage, each measured frame's time
};

struct LoadStep {
  int sessions = 0;
  std::vector<SessionLoad> per_session;
  double measured_s = 0.0;
  std::optional<double> server_cores;  // CPU seconds per second over the measured time
  std::optional<double> server_rss_mib;
  double client_cores = 0.0;  // this process's CPU seconds per second (it shares the machine when local)
  int refused = 0;            // sessions the server refused (at capacity); not in the figures below
  int admitted() const { return sessions - refused; }
  // Over the admitted sessions: the worst posed fps, the worst p99, the sum of posed fps.
  double min_posed_fps = 0.0;
  double median_posed_fps = 0.0;
  double max_p99_ms = 0.0;
  double total_posed_fps = 0.0;
  double max_ate_percent = 0.0;
  bool met = false;
  // Per stage over every session's measured frames: the median, milliseconds.
  std::map<std::string, double> stage_median_ms;
};

// Runs `sessions` sessions at once for options.seconds each (session i starts i · ramp_s, or
// without a ramp i / (sessions · fps), seconds after the first, so they do not send in lockstep).
// The server's usage is measured while every session runs past its warm-up. Errors: bad options, a connection
// that cannot be made. A session that fails is reported in its `error`, not as an error here.
absl::StatusOr<LoadStep> RunLoadStep(std::shared_ptr<const EncodedClip> clip, int sessions, const LoadOptions& options);

}  // namespace marrt::client
