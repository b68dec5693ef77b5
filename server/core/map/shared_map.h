// One session's map as the cameras that join it see it (the brief: several cameras share one
// session and one world frame). The camera that created the session publishes a snapshot of its
// map (Map::Described(): keyframes with their ORB descriptors and the points they describe)
// after keyframes (and at least every 30 frames) while some camera waits to join; a joining camera's pipeline
// relocalises into the newest snapshot (TrackingPipeline::JoinSharedMap) and from then on
// reports its poses in the creator's world frame. The maps are not merged afterwards: each
// camera extends its own copy, in the same world frame and unit.
// Thread-safe: the creator's and the joiners' worker threads meet here.
#pragma once

#include <cstdint>
#include <memory>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "server/core/map/map.h"

namespace marrt {

class SharedMap {
 public:
  // The creator: whether a snapshot is wanted (a camera waits to join).
  bool Wanted() const {
    absl::MutexLock lock(&mu_);
    return waiting_ > 0;
  }
  void Publish(std::shared_ptr<const Map> map) {
    absl::MutexLock lock(&mu_);
    map_ = std::move(map);
    ++version_;
  }
  // A joiner: waiting (true) until it has joined (false).
  void SetWaiting(bool waiting) {
    absl::MutexLock lock(&mu_);
    waiting_ += waiting ? 1 : -1;
  }
  // The newest snapshot if it is newer than `*version` (which is updated), else null.
  std::shared_ptr<const Map> Newer(uint64_t* version) const {
    absl::MutexLock lock(&mu_);
    if (version_ == *version) return nullptr;
    *version = version_;
    return map_;
  }

 private:
  mutable absl::Mutex mu_;
  std::shared_ptr<const Map> map_ ABSL_GUARDED_BY(mu_);
  uint64_t version_ ABSL_GUARDED_BY(mu_) = 0;
  int waiting_ ABSL_GUARDED_BY(mu_) = 0;
};

}  // namespace marrt
