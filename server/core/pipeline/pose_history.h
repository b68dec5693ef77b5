// The poses a session has reported in its current world frame, live or revised since, kept so
// that they can be sent again when the map's unit changes (SCal, thesis 4.1.4: a monocular map
// becomes metric after poses were reported in its first-baseline unit). Every pose a client
// holds is then re-expressed as a revised pose, not only the poses reported from then on.
// Bounded: the newest `capacity` frames. O(log n) to record, O(n) to rescale.
#pragma once

#include <cstdint>
#include <deque>
#include <functional>

#include "server/core/util/rigid3.h"
#include "server/core/util/sim3.h"

namespace marrt {

// A better pose for an earlier frame, found later (when a map initialises, when its unit changes).
struct RevisedPose {
  uint64_t sequence = 0;  // FrameReport::sequence of that frame
  Rigid3d world_from_cam;
};

class PoseHistory {
 public:
  explicit PoseHistory(int capacity) : capacity_(capacity) {}

  // The newest pose of frame `sequence`: replaces one recorded before for the same frame.
  void Record(uint64_t sequence, const Rigid3d& world_from_cam);
  // Every length multiplied by `s` (the world frame's origin fixed, as Map::Rescale does).
  void Rescale(double s);
  // The world moved under the poses (a loop closed): each frame's camera is where
  // new_from_old_world(its sequence) puts it.
  void Move(const std::function<Sim3d(uint64_t sequence)>& new_from_old_world);
  void Clear() { poses_.clear(); }

  // Oldest first, one per frame.
  const std::deque<RevisedPose>& poses() const { return poses_; }

 private:
  int capacity_;
  std::deque<RevisedPose> poses_;
};

}  // namespace marrt
