// A camera's motion per second in its own frame, cam(t + dt)_from_cam(t) ≈ (Exp(dt ω), dt v):
// what the motion model measures between tracked frames and the rolling-shutter correction
// (camera/rolling_shutter.h) moves each image row by.
#pragma once

#include <Eigen/Core>

namespace marrt {

struct CameraVelocity {
  Eigen::Vector3d angular_rad_s = Eigen::Vector3d::Zero();  // axis-angle vector per second
  Eigen::Vector3d linear_per_s = Eigen::Vector3d::Zero();   // map units per second
};

}  // namespace marrt
