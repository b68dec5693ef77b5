// Per-stage timing. Every pipeline stage is timed per frame and the timings travel in each
// response: the time-complexity analysis of the thesis (chapter 5) is checked against them, so
// they are part of the design, not a debug aid.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

namespace marrt {

struct StageTiming {
  std::string stage;
  int64_t micros = 0;
};

// Ordered stage timings of one frame. Recording the same stage twice adds to it.
class StageTimings {
 public:
  void Add(const std::string& stage, int64_t micros);
  const std::vector<StageTiming>& entries() const { return entries_; }
  int64_t Total() const;
  void Clear() { entries_.clear(); }

 private:
  std::vector<StageTiming> entries_;
};

class Stopwatch {
 public:
  Stopwatch() : start_(std::chrono::steady_clock::now()) {}
  int64_t ElapsedMicros() const {
    return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now() - start_).count();
  }
  double ElapsedSeconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }

 private:
  std::chrono::steady_clock::time_point start_;
};

// Adds the scope's duration to `timings` under `stage` when it ends.
class ScopedStageTimer {
 public:
  ScopedStageTimer(StageTimings* timings, std::string stage) : timings_(timings), stage_(std::move(stage)) {}
  ~ScopedStageTimer() { timings_->Add(stage_, watch_.ElapsedMicros()); }
  ScopedStageTimer(const ScopedStageTimer&) = delete;
  ScopedStageTimer& operator=(const ScopedStageTimer&) = delete;

 private:
  StageTimings* timings_;
  std::string stage_;
  Stopwatch watch_;
};

}  // namespace marrt
