// A one-slot, latest-wins mailbox between a producer (the stream reactor) and a consumer (the
// session's worker): putting an item while an older one still waits replaces it and hands the
// older one back, so the producer can answer it as dropped. Real-time tracking wants the newest
// frame, never a backlog. Not internally synchronised: the owner guards it (SessionWorker does).
#pragma once

#include <optional>
#include <utility>

namespace marrt {

template <typename T>
class LatestMailbox {
 public:
  // Stores `item`; returns the item it displaced, if one was waiting.
  std::optional<T> Put(T item) {
    std::optional<T> displaced = std::exchange(slot_, std::move(item));
    return displaced;
  }

  // Takes the waiting item, if any.
  std::optional<T> Take() { return std::exchange(slot_, std::nullopt); }

  bool empty() const { return !slot_.has_value(); }

 private:
  std::optional<T> slot_;
};

}  // namespace marrt
