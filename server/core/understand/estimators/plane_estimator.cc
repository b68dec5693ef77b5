#include "server/core/understand/estimators/plane_estimator.h"

#include <glog/logging.h>
#include <Eigen/Eigenvalues>

namespace marrt {

void PlaneEstimator::Estimate(std::span<const int> sample, std::vector<Model>* models) const {
  CHECK_EQ(static_cast<int>(sample.size()), kMinSampleSize);
  models->clear();
  const Eigen::Vector3d& a = points_[sample[0]];
  const Eigen::Vector3d u = points_[sample[1]] - a, v = points_[sample[2]] - a;
  const Eigen::Vector3d n = u.cross(v);
  // Collinear: the cross product is tiny against the edges it came from.
  if (!(n.norm() > 1e-9 * u.norm() * v.norm()) || !n.allFinite()) return;
  Plane3d plane;
  plane.normal = n.normalized();
  plane.offset = -plane.normal.dot(a);
  models->push_back(plane);
}

bool PlaneEstimator::Refine(std::span<const int> inliers, Model* plane) const {
  if (inliers.size() < static_cast<size_t>(kMinSampleSize)) return false;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (int i : inliers) centroid += points_[i];
  centroid /= static_cast<double>(inliers.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (int i : inliers) {
    const Eigen::Vector3d d = points_[i] - centroid;
    scatter += d * d.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(scatter);  // ascending eigenvalues
  if (eigen.info() != Eigen::Success) return false;
  // A line of points leaves the plane's normal undetermined.
  if (!(eigen.eigenvalues()(1) > 1e-12 * eigen.eigenvalues()(2))) return false;
  Eigen::Vector3d n = eigen.eigenvectors().col(0);
  if (n.dot(plane->normal) < 0.0) n = -n;  // keep the side the caller chose
  plane->normal = n;
  plane->offset = -n.dot(centroid);
  return true;
}

}  // namespace marrt
