// Sim3d: a similarity b_from_a, x_b = scale * (rotation * x_a) + translation: a rigid transform
// that also changes the unit. Loop closure (map/pose_graph.h) corrects a monocular map's drift
// in position, orientation and scale with it. Same conventions as Rigid3d (rigid3.h).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "server/core/util/rigid3.h"

namespace marrt {

struct Sim3d {
  double scale = 1.0;
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Sim3d() = default;
  Sim3d(double s, const Eigen::Quaterniond& q, const Eigen::Vector3d& t)
      : scale(s), rotation(q.normalized()), translation(t) {}
  explicit Sim3d(const Rigid3d& rigid) : rotation(rigid.rotation), translation(rigid.translation) {}

  Sim3d Inverse() const {
    const Eigen::Quaterniond inv = rotation.conjugate();
    return Sim3d(1.0 / scale, inv, -(inv * translation) / scale);
  }
  Eigen::Vector3d operator*(const Eigen::Vector3d& x_a) const { return scale * (rotation * x_a) + translation; }
};

// c_from_a = c_from_b * b_from_a.
inline Sim3d operator*(const Sim3d& c_from_b, const Sim3d& b_from_a) {
  return Sim3d(c_from_b.scale * b_from_a.scale, c_from_b.rotation * b_from_a.rotation,
               c_from_b.scale * (c_from_b.rotation * b_from_a.translation) + c_from_b.translation);
}

// A camera's pose in a world whose unit a similarity changed: the similarity cam_from_world
// (scale s) maps world points into a camera frame s times the camera's own unit, so the rigid
// pose of the camera in that world is (rotation, translation / s).
inline Rigid3d RigidCamFromWorld(const Sim3d& cam_from_world) {
  return Rigid3d(cam_from_world.rotation, cam_from_world.translation / cam_from_world.scale);
}

}  // namespace marrt
