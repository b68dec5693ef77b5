// The reprojection residual every pose and structure refinement of the Scene Understander
// minimises (thesis 4.4.4, Solver: non-minimal refinement): a world point mapped into a camera
// by cam_from_world = (q, t), divided by its depth, against the normalised observation. Templated
// for Ceres' automatic differentiation; local bundle adjustment minimises it, and the tests hold
// the absolute-pose refiner's own Levenberg–Marquardt (absolute_pose_refiner.h, the same error
// with an analytic Jacobian) to the minimum Ceres reaches on it. O(1).
#pragma once

#include <ceres/rotation.h>

#include <Eigen/Core>

namespace marrt {

template <typename T>
void ReprojectionResidual(const T* q_wxyz, const T* t, const T* point_world, const Eigen::Vector2d& xy, T* residual) {
  T c[3];
  ceres::UnitQuaternionRotatePoint(q_wxyz, point_world, c);
  c[0] += t[0];
  c[1] += t[1];
  c[2] += t[2];
  // Points that cross behind the camera during the iterations are not divided by ~0.
  const T z = c[2] > T(1e-9) ? c[2] : T(1e-9);
  residual[0] = c[0] / z - T(xy.x());
  residual[1] = c[1] / z - T(xy.y());
}

}  // namespace marrt
