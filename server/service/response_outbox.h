// The responses a server stream still has to write, with at most one write in flight (gRPC's
// rule for a reactor). Bounded: a client that stops reading loses the oldest answers, counted,
// never the server's memory. A map delta (outputs.map) is never lost with them: the oldest answer
// without one goes first, and when every queued answer carries one, the dropped delta is merged
// into the next (a client's copy of the map stays exact). Not synchronised: the owning reactor
// guards it with its mutex.
#pragma once

#include <chrono>
#include <deque>

#include "marrt/v1/marrt.pb.h"
#include "server/service/response_proto.h"

namespace marrt {

class ResponseOutbox {
 public:
  explicit ResponseOutbox(int max_queued) : max_queued_(max_queued) {}

  // Queues `response`; true if the oldest queued one was dropped to make room.
  bool Push(v1::TrackResponse response) {
    const bool full = !queue_.empty() && static_cast<int>(queue_.size()) >= max_queued_;
    if (full) {
      auto victim = queue_.begin();
      while (victim != queue_.end() && victim->has_map()) ++victim;
      if (victim != queue_.end()) {
        queue_.erase(victim);
      } else {
        v1::TrackResponse dropped = std::move(queue_.front());
        queue_.pop_front();
        v1::TrackResponse& successor = queue_.empty() ? response : queue_.front();
        if (successor.has_map()) {
          MergeMapUpdate(dropped.map(), successor.mutable_map());
        } else {
          *successor.mutable_map() = dropped.map();
        }
      }
    }
    queue_.push_back(std::move(response));
    return full;
  }

  // The message to write now, or nullptr if one is in flight or none is queued. It stays valid
  // until WriteDone().
  const v1::TrackResponse* StartNext() {
    if (writing_ || queue_.empty()) return nullptr;
    in_flight_ = std::move(queue_.front());
    queue_.pop_front();
    writing_ = true;
    write_started_ = std::chrono::steady_clock::now();
    return &in_flight_;
  }

  void WriteDone() { writing_ = false; }
  void Clear() { queue_.clear(); }
  bool writing() const { return writing_; }
  // A write has been in flight for longer than `seconds`: the client has stopped reading.
  bool StalledFor(std::chrono::steady_clock::time_point now, double seconds) const {
    return writing_ && std::chrono::duration<double>(now - write_started_).count() > seconds;
  }
  bool empty() const { return queue_.empty(); }

 private:
  const int max_queued_;
  std::deque<v1::TrackResponse> queue_;
  v1::TrackResponse in_flight_;
  bool writing_ = false;
  std::chrono::steady_clock::time_point write_started_;
};

}  // namespace marrt
