#include "server/core/pipeline/pose_history.h"

#include <algorithm>

#include "server/core/util/world_correction.h"

namespace marrt {

void PoseHistory::Record(uint64_t sequence, const Rigid3d& world_from_cam) {
  if (capacity_ <= 0) return;
  const auto at = std::lower_bound(poses_.begin(), poses_.end(), sequence,
                                   [](const RevisedPose& p, uint64_t s) { return p.sequence < s; });
  if (at != poses_.end() && at->sequence == sequence) {
    at->world_from_cam = world_from_cam;
    return;
  }
  if (at == poses_.begin() && static_cast<int>(poses_.size()) >= capacity_) return;  // older than any kept
  poses_.insert(at, {sequence, world_from_cam});
  while (static_cast<int>(poses_.size()) > capacity_) poses_.pop_front();
}

void PoseHistory::Rescale(double s) {
  for (RevisedPose& p : poses_) p.world_from_cam.translation *= s;
}

void PoseHistory::Move(const std::function<Sim3d(uint64_t sequence)>& new_from_old_world) {
  for (RevisedPose& p : poses_) {
    const Sim3d moved = new_from_old_world(p.sequence);
    p.world_from_cam = MoveWorldFrom(moved, p.world_from_cam);
  }
}

}  // namespace marrt
