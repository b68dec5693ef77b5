// How busy the server's cores are: the process's CPU time (user + system, getrusage) per second
// of wall time, averaged exponentially over a few seconds, against the cores it may use (its
// CPU affinity, and a cgroup v2 quota such as a Kubernetes CPU limit). Admission control
// (capacity_guard.h) and the metrics read it. Sampled on a thread of its own every `period_s`;
// tests drive Sample() by hand with their own clocks.
#pragma once

#include <functional>
#include <thread>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"

namespace marrt {

// The cores this process may run on: the CPUs of its affinity mask, capped by the cgroup v2
// quota (/sys/fs/cgroup/cpu.max "QUOTA PERIOD", the cgroup the process sees as its root, as in a
// container) when one is set, which may be a fraction of a core.
double UsableCores();

// The process's CPU time so far, seconds.
double ProcessCpuSeconds();

struct CpuLoadMeterOptions {
  double window_s = 3.0;   // the time constant of the average
  double period_s = 0.25;  // how often the own thread samples (0: no thread; call Sample())
};

class CpuLoadMeter {
 public:
  using Clock = std::function<double()>;  // seconds, monotonic
  // `cpu_seconds` and `now_s` default to ProcessCpuSeconds and the steady clock.
  explicit CpuLoadMeter(const CpuLoadMeterOptions& options, Clock cpu_seconds = nullptr, Clock now_s = nullptr);
  ~CpuLoadMeter();
  CpuLoadMeter(const CpuLoadMeter&) = delete;
  CpuLoadMeter& operator=(const CpuLoadMeter&) = delete;

  // Reads both clocks and folds the cores used since the last sample into the average.
  void Sample();
  // The average cores in use (0 until the first interval is sampled).
  double cores_used() const;

 private:
  void Run();

  const CpuLoadMeterOptions options_;
  const Clock cpu_seconds_;
  const Clock now_s_;
  mutable absl::Mutex mu_;
  double last_cpu_s_ ABSL_GUARDED_BY(mu_) = 0.0;
  double last_now_s_ ABSL_GUARDED_BY(mu_) = 0.0;
  double cores_ ABSL_GUARDED_BY(mu_) = 0.0;
  bool stop_ ABSL_GUARDED_BY(mu_) = false;
  std::thread thread_;
};

}  // namespace marrt
