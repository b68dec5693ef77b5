// Rigid3d: a rigid transform b_from_a that maps a point in frame a to frame b,
// x_b = rotation * x_a + translation. The one pose convention of marrt; names that hold
// one say both frames (cam_from_world, world_from_cam). Loaders convert each data set's
// convention at the edge (see server/core/util/trajectory_io.h).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace marrt {

struct Rigid3d {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Rigid3d() = default;
  Rigid3d(const Eigen::Quaterniond& q, const Eigen::Vector3d& t) : rotation(q.normalized()), translation(t) {}
  Rigid3d(const Eigen::Matrix3d& r, const Eigen::Vector3d& t)
      : rotation(Eigen::Quaterniond(r).normalized()), translation(t) {}

  static Rigid3d FromMatrix3x4(const Eigen::Matrix<double, 3, 4>& m) {
    return Rigid3d(Eigen::Matrix3d(m.leftCols<3>()), Eigen::Vector3d(m.col(3)));
  }

  Eigen::Matrix3d RotationMatrix() const { return rotation.toRotationMatrix(); }

  Eigen::Matrix<double, 3, 4> Matrix3x4() const {
    Eigen::Matrix<double, 3, 4> m;
    m.leftCols<3>() = RotationMatrix();
    m.col(3) = translation;
    return m;
  }

  Eigen::Matrix4d Matrix4() const {
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    m.topRows<3>() = Matrix3x4();
    return m;
  }

  // a_from_b for this b_from_a.
  Rigid3d Inverse() const {
    const Eigen::Quaterniond inv = rotation.conjugate();
    return Rigid3d(inv, -(inv * translation));
  }

  Eigen::Vector3d operator*(const Eigen::Vector3d& x_a) const { return rotation * x_a + translation; }
};

// c_from_a = c_from_b * b_from_a.
inline Rigid3d operator*(const Rigid3d& c_from_b, const Rigid3d& b_from_a) {
  return Rigid3d(c_from_b.rotation * b_from_a.rotation,
                 c_from_b.rotation * b_from_a.translation + c_from_b.translation);
}

// Angle of the rotation between two orientations, in degrees.
inline double RotationAngleDeg(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return Eigen::AngleAxisd(a.conjugate() * b).angle() * 180.0 / 3.14159265358979323846;
}

}  // namespace marrt
