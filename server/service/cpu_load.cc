#include "server/service/cpu_load.h"

#include <sched.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <string>

#include "absl/time/time.h"

namespace marrt {

double UsableCores() {
  double cores = 0.0;
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof(set), &set) == 0) cores = CPU_COUNT(&set);
  if (cores < 1.0) cores = std::max(1u, std::thread::hardware_concurrency());
  std::ifstream quota_file("/sys/fs/cgroup/cpu.max");
  std::string quota;
  double period = 0.0;
  if (quota_file >> quota >> period && quota != "max" && period > 0.0) {
    try {
      const double limit = std::stod(quota) / period;
      if (limit > 0.0) cores = std::min(cores, limit);
    } catch (const std::exception&) {
      // Not a number: no quota to honour.
    }
  }
  return std::max(cores, 0.01);  // a 500m Kubernetes limit is half a core, not one
}

double ProcessCpuSeconds() {
  rusage usage{};
  if (getrusage(RUSAGE_SELF, &usage) != 0) return 0.0;
  auto seconds = [](const timeval& t) { return static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_usec); };
  return seconds(usage.ru_utime) + seconds(usage.ru_stime);
}

CpuLoadMeter::CpuLoadMeter(const CpuLoadMeterOptions& options, Clock cpu_seconds, Clock now_s)
    : options_(options),
      cpu_seconds_(cpu_seconds ? std::move(cpu_seconds) : Clock(ProcessCpuSeconds)),
      now_s_(now_s ? std::move(now_s) : Clock([] {
        return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
      })) {
  last_cpu_s_ = cpu_seconds_();
  last_now_s_ = now_s_();
  if (options_.period_s > 0.0) thread_ = std::thread([this] { Run(); });
}

CpuLoadMeter::~CpuLoadMeter() {
  {
    absl::MutexLock lock(&mu_);
    stop_ = true;
  }
  if (thread_.joinable()) thread_.join();
}

void CpuLoadMeter::Sample() {
  const double cpu = cpu_seconds_();
  const double now = now_s_();
  absl::MutexLock lock(&mu_);
  const double dt = now - last_now_s_;
  if (!(dt > 0.0)) return;
  const double cores = std::max(0.0, (cpu - last_cpu_s_) / dt);
  const double keep = options_.window_s > 0.0 ? std::exp(-dt / options_.window_s) : 0.0;
  cores_ = keep * cores_ + (1.0 - keep) * cores;
  last_cpu_s_ = cpu;
  last_now_s_ = now;
}

double CpuLoadMeter::cores_used() const {
  absl::MutexLock lock(&mu_);
  return cores_;
}

void CpuLoadMeter::Run() {
  for (;;) {
    {
      absl::MutexLock lock(&mu_);
      if (mu_.AwaitWithTimeout(absl::Condition(&stop_), absl::Seconds(options_.period_s))) return;
    }
    Sample();
  }
}

}  // namespace marrt
