// Constant-velocity prediction of the camera (the motion model trackers such as ORB-SLAM start
// each frame from): the next pose is the last tracked pose moved once more by the motion between
// the last two tracked frames. Tracking's PnP scores and refines the prediction before it runs
// the robust scheme (pnp_estimator.h: at tracking's high inlier ratios the prediction is kept and
// the hypotheses are never drawn). The chain breaks by itself when the pose came from elsewhere
// (initialisation, relocalisation, a loss): the prediction is then the current pose. O(1).
#pragma once

#include <optional>

#include "server/core/util/rigid3.h"

namespace marrt {

class MotionModel {
 public:
  // A frame was tracked from `before` (the pose the pipeline held) to `after`.
  void Tracked(const Rigid3d& before, const Rigid3d& after) {
    motion_.reset();
    if (last_ && Same(*last_, before)) motion_ = after * before.Inverse();
    last_ = after;
  }

  // The next frame's predicted cam_from_world, `current` being the pose the pipeline holds.
  Rigid3d Predict(const Rigid3d& current) const {
    if (!motion_ || !last_ || !Same(*last_, current)) return current;
    return *motion_ * current;
  }

 private:
  static bool Same(const Rigid3d& a, const Rigid3d& b) {
    return a.translation == b.translation && a.rotation.coeffs() == b.rotation.coeffs();
  }

  std::optional<Rigid3d> last_;    // the last tracked pose
  std::optional<Rigid3d> motion_;  // last_ from the tracked pose before it, when that was the one before
};

}  // namespace marrt
