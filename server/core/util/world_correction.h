// How a loop closure moved the world under one keyframe (map/loop_closure.h): a point that
// keyframe placed at x is at new_from_old_world * x now. What the map does not hold — anchors,
// the poses a client keeps — follows the correction of the keyframe current when it was made:
// the newest keyframe made at or before its frame, whose part of the map it was placed in.
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

#include "server/core/util/rigid3.h"
#include "server/core/util/sim3.h"

namespace marrt {

struct WorldCorrection {
  uint64_t sequence = 0;  // the frame the keyframe was made at (FrameReport::sequence)
  Sim3d new_from_old_world;
};

// The correction of the newest keyframe made at or before frame `sequence` (the oldest
// keyframe's for an earlier frame; identity for none). `corrections` sorted by sequence. O(log n).
inline Sim3d CorrectionAt(const std::vector<WorldCorrection>& corrections, uint64_t sequence) {
  if (corrections.empty()) return Sim3d();
  auto at = std::upper_bound(corrections.begin(), corrections.end(), sequence,
                             [](uint64_t s, const WorldCorrection& c) { return s < c.sequence; });
  if (at != corrections.begin()) --at;
  return at->new_from_old_world;
}

// A frame (an anchor's, a camera's: world_from_x) carried by a correction: its origin moves as a
// point does, its axes turn with the correction (its unit is its own).
inline Rigid3d MoveWorldFrom(const Sim3d& new_from_old_world, const Rigid3d& old_world_from_x) {
  return Rigid3d(new_from_old_world.rotation * old_world_from_x.rotation,
                 new_from_old_world * old_world_from_x.translation);
}

}  // namespace marrt
