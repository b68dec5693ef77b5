// Admission control past capacity (issue 17): a new stream is refused with RESOURCE_EXHAUSTED
// and a retry hint when admitting it would push the server's measured CPU load (cpu_load.h)
// above --max-cpu-load of its usable cores, instead of admitting it and letting every session
// degrade. A stream's expected cost is what the settled streams cost on average; streams
// admitted within the last two load windows are not yet (fully) in the measured load, so each is
// charged that cost on top (with none settled: the cost seen earlier, or what the lagging average
// shows so far): a burst of opens cannot all slip in before the average catches up.
// With none running, any stream is admitted (--max-sessions still bounds the count). Right after
// streams end the average still holds their load for a few seconds: a refusal then asks the
// client to come back after one window (the retry hint).
#pragma once

#include <deque>
#include <memory>
#include <string>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"
#include "server/service/cpu_load.h"

namespace marrt {

struct CapacityGuardOptions {
  // Of the usable cores; 0 turns the guard off (the default; the container image runs with 0.9).
  double max_cpu_load = 0.0;
  CpuLoadMeterOptions meter;
  absl::Status Check() const;
};

// What admission is judged on.
struct LoadPicture {
  double used_cores = 0.0;  // the measured average
  double usable_cores = 1.0;
  int running = 0;              // streams open now
  int recent = 0;               // of them, admitted within the last two windows
  double known_per_stream = 0;  // a settled stream's cost seen earlier (0: none yet)
};

// The verdict for one more stream: OK, or RESOURCE_EXHAUSTED saying the load, the limit, and
// when to try again.
absl::Status JudgeAdmission(const LoadPicture& load, const CapacityGuardOptions& options);

class CapacityGuard {
 public:
  // `meter` null: one of its own on the process's CPU time, with its sampling thread while the
  // guard is on (off, the metrics sample it when they read it).
  // `now_s`: the clock of the admissions' times (default: steady).
  explicit CapacityGuard(const CapacityGuardOptions& options, std::unique_ptr<CpuLoadMeter> meter = nullptr,
                         CpuLoadMeter::Clock now_s = nullptr);

  // Whether one more stream may open now, `running` streams being open; an admitted one is
  // counted as recent from here (check and reservation in one step).
  absl::Status Admit(int running);
  // The retry hint of a refusal: the `grpc-retry-pushback-ms` trailer (gRPC's own, which clients
  // with a retry policy honour), milliseconds as text.
  std::string RetryPushbackMs() const;

  // With the guard off the meter has no thread of its own: this samples it first (the average
  // since the previous read).
  double used_cores() const {
    if (options_.max_cpu_load <= 0.0) meter_->Sample();
    return meter_->cores_used();
  }
  double usable_cores() const { return usable_cores_; }
  const CapacityGuardOptions& options() const { return options_; }

 private:
  const CapacityGuardOptions options_;
  const double usable_cores_;
  std::unique_ptr<CpuLoadMeter> meter_;
  const CpuLoadMeter::Clock now_s_;
  absl::Mutex mu_;
  std::deque<double> admitted_at_ ABSL_GUARDED_BY(mu_);  // times of the recent admissions
  double known_per_stream_ ABSL_GUARDED_BY(mu_) = 0.0;
};

}  // namespace marrt
