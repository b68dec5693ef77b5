// Constant-velocity prediction of the camera (the motion model trackers such as ORB-SLAM start
// each frame from): the next pose is the last tracked pose moved on by the motion between the
// last two tracked frames, scaled to the time that has passed (under load, frames superseded
// in between make the gaps uneven; without increasing timestamps, one frame's motion). Tracking's
// PnP scores and refines the prediction before it runs the robust scheme (pnp_estimator.h: at
// tracking's high inlier ratios the prediction is kept and the hypotheses are never drawn). The
// chain breaks by itself when the pose came from elsewhere (initialisation, relocalisation, a
// loss): the prediction is then the current pose. O(1).
#pragma once

#include <algorithm>
#include <cmath>
#include <optional>

#include <Eigen/Geometry>

#include "server/core/util/camera_velocity.h"
#include "server/core/util/rigid3.h"

namespace marrt {

class MotionModel {
 public:
  // A frame at `timestamp_s` was tracked from `before` (the pose the pipeline held) to `after`.
  void Tracked(const Rigid3d& before, const Rigid3d& after, double timestamp_s) {
    motion_.reset();
    if (last_ && Same(*last_, before)) {
      motion_ = after * before.Inverse();
      motion_dt_s_ = timestamp_s - last_timestamp_s_;
    }
    last_ = after;
    last_timestamp_s_ = timestamp_s;
  }

  // The world frame moved under the pipeline (a bundle adjustment carried the pose it holds from
  // `before` to `after`): the velocity, relative to the camera, holds on.
  void Rebase(const Rigid3d& before, const Rigid3d& after) {
    if (last_ && Same(*last_, before)) last_ = after;
  }

  // The camera's velocity over the last tracked motion, `current` being the pose the pipeline
  // holds; none when the chain is broken or the motion took no time.
  std::optional<CameraVelocity> Velocity(const Rigid3d& current) const {
    if (!motion_ || !last_ || !Same(*last_, current)) return std::nullopt;
    return VelocityOf(*motion_, motion_dt_s_);
  }

  // The velocity of a move from the held pose `current` to `next` at `timestamp_s` (a frame not
  // yet Tracked); none when `current` is not the last tracked pose or no time passed.
  std::optional<CameraVelocity> VelocityTo(const Rigid3d& current, const Rigid3d& next, double timestamp_s) const {
    if (!last_ || !Same(*last_, current)) return std::nullopt;
    return VelocityOf(next * current.Inverse(), timestamp_s - last_timestamp_s_);
  }

  // The predicted cam_from_world of a frame at `timestamp_s`, `current` being the pose the
  // pipeline holds.
  Rigid3d Predict(const Rigid3d& current, double timestamp_s) const {
    if (!motion_ || !last_ || !Same(*last_, current)) return current;
    const double dt = timestamp_s - last_timestamp_s_;
    // The share of the last motion to apply: the time ratio, at most kMaxExtrapolation (a long
    // gap is no longer constant velocity; the robust scheme takes over when it misses).
    const double share = motion_dt_s_ > 0.0 && dt > 0.0 && std::isfinite(dt / motion_dt_s_)
                             ? std::min(dt / motion_dt_s_, kMaxExtrapolation)
                             : 1.0;
    return Scaled(*motion_, share) * current;
  }

 private:
  static constexpr double kMaxExtrapolation = 4.0;

  static std::optional<CameraVelocity> VelocityOf(const Rigid3d& motion, double dt_s) {
    if (!(dt_s > 0.0) || !std::isfinite(dt_s)) return std::nullopt;
    const Eigen::AngleAxisd turn(motion.rotation);
    CameraVelocity v;
    v.angular_rad_s = turn.angle() / dt_s * turn.axis();
    v.linear_per_s = motion.translation / dt_s;
    return v;
  }

  static bool Same(const Rigid3d& a, const Rigid3d& b) {
    return a.translation == b.translation && a.rotation.coeffs() == b.rotation.coeffs();
  }

  // `motion` applied `share` times: its rotation angle and its translation scaled (first order in
  // the rotation, which is small between frames).
  static Rigid3d Scaled(const Rigid3d& motion, double share) {
    if (share == 1.0) return motion;
    const Eigen::AngleAxisd turn(motion.rotation);
    return Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(share * turn.angle(), turn.axis())),
                   share * motion.translation);
  }

  std::optional<Rigid3d> last_;    // the last tracked pose
  double last_timestamp_s_ = 0.0;  // its frame's time
  std::optional<Rigid3d> motion_;  // last_ from the tracked pose before it, when that was the one before
  double motion_dt_s_ = 0.0;       // the time that motion took
};

}  // namespace marrt
