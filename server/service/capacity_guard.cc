#include "server/service/capacity_guard.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "absl/strings/str_format.h"

namespace marrt {

absl::Status CapacityGuardOptions::Check() const {
  if (!(max_cpu_load >= 0.0 && max_cpu_load <= 1.0)) {
    return absl::InvalidArgumentError("--max-cpu-load must lie in [0, 1] (0: no CPU admission control)");
  }
  if (!(meter.window_s > 0.0 && meter.window_s <= 600.0)) {
    return absl::InvalidArgumentError("the CPU load window must lie in (0, 600] s");
  }
  if (!(meter.period_s > 0.0 && meter.period_s <= meter.window_s)) {
    return absl::InvalidArgumentError("the CPU load sampling period must lie in (0, the window]");
  }
  return absl::OkStatus();
}

namespace {

// The guard off, no sampling thread: the metrics sample the meter as they read it.
CpuLoadMeterOptions MeterOptions(const CapacityGuardOptions& options) {
  CpuLoadMeterOptions meter = options.meter;
  if (options.max_cpu_load <= 0.0) meter.period_s = 0.0;
  return meter;
}

}  // namespace

absl::Status JudgeAdmission(const LoadPicture& load, const CapacityGuardOptions& options) {
  if (options.max_cpu_load <= 0.0 || load.running <= 0 || !std::isfinite(load.used_cores)) return absl::OkStatus();
  const int settled = load.running - load.recent;
  // All recent: the cost seen earlier, or at least what the lagging average shows so far.
  const double per_stream =
      settled >= 1 ? load.used_cores / settled : std::max(load.known_per_stream, load.used_cores / load.running);
  if (!(per_stream > 0.0)) return absl::OkStatus();  // nothing measured yet
  const double limit = options.max_cpu_load * load.usable_cores;
  const double projected = load.used_cores + per_stream * (load.recent + 1);
  if (projected <= limit) return absl::OkStatus();
  return absl::ResourceExhaustedError(absl::StrFormat(
      "the server is at capacity: %d streams use %.2f of its %.2f cores (%.2f a stream), and one more would take "
      "it past --max-cpu-load %.2f (%.2f cores); try again in %.0f s, or another replica",
      load.running, load.used_cores, load.usable_cores, per_stream, options.max_cpu_load, limit,
      std::ceil(options.meter.window_s)));
}

CapacityGuard::CapacityGuard(const CapacityGuardOptions& options, std::unique_ptr<CpuLoadMeter> meter,
                             CpuLoadMeter::Clock now_s)
    : options_(options),
      usable_cores_(UsableCores()),
      meter_(meter ? std::move(meter) : std::make_unique<CpuLoadMeter>(MeterOptions(options))),
      now_s_(now_s ? std::move(now_s) : CpuLoadMeter::Clock([] {
        return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
      })) {}

absl::Status CapacityGuard::Admit(int running) {
  if (options_.max_cpu_load <= 0.0) return absl::OkStatus();
  const double now = now_s_();
  absl::MutexLock lock(&mu_);
  while (!admitted_at_.empty() && now - admitted_at_.front() > 2.0 * options_.meter.window_s) admitted_at_.pop_front();
  LoadPicture load;
  load.used_cores = meter_->cores_used();
  load.usable_cores = usable_cores_;
  load.running = running;
  load.recent = std::min(running, static_cast<int>(admitted_at_.size()));
  if (load.running - load.recent >= 1) known_per_stream_ = load.used_cores / (load.running - load.recent);
  load.known_per_stream = known_per_stream_;
  absl::Status verdict = JudgeAdmission(load, options_);
  if (verdict.ok()) admitted_at_.push_back(now);
  return verdict;
}

std::string CapacityGuard::RetryPushbackMs() const {
  return absl::StrFormat("%d", static_cast<int>(std::ceil(options_.meter.window_s) * 1000.0));
}

}  // namespace marrt
