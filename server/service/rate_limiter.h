// A token bucket: `rate` events a second on average, a burst of up to one second's worth
// (at least one). Used for --max-fps-per-session. Not thread-safe (the owner's lock guards it).
#pragma once

#include <algorithm>
#include <chrono>

namespace marrt {

class RateLimiter {
 public:
  using Clock = std::chrono::steady_clock;

  // rate <= 0: no limit.
  explicit RateLimiter(double rate) : rate_(rate), capacity_(std::max(1.0, rate)), tokens_(capacity_) {}

  // Whether one more event may happen at `now` (and takes its token if so).
  bool Allow(Clock::time_point now = Clock::now()) {
    if (rate_ <= 0.0) return true;
    if (started_) {
      const double elapsed_s = std::chrono::duration<double>(now - last_).count();
      tokens_ = std::min(capacity_, tokens_ + std::max(0.0, elapsed_s) * rate_);
    }
    started_ = true;
    last_ = now;
    if (tokens_ < 1.0) return false;
    tokens_ -= 1.0;
    return true;
  }

 private:
  double rate_;
  double capacity_;
  double tokens_;
  bool started_ = false;
  Clock::time_point last_;
};

}  // namespace marrt
