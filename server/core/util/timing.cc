#include "server/core/util/timing.h"

namespace marrt {

void StageTimings::Add(const std::string& stage, int64_t micros) {
  for (auto& e : entries_) {
    if (e.stage == stage) {
      e.micros += micros;
      return;
    }
  }
  entries_.push_back({stage, micros});
}

int64_t StageTimings::Total() const {
  int64_t total = 0;
  for (const auto& e : entries_) total += e.micros;
  return total;
}

}  // namespace marrt
