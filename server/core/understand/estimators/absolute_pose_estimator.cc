#include "server/core/understand/estimators/absolute_pose_estimator.h"

#include <array>

#include <glog/logging.h>

#include "server/core/understand/estimators/residuals.h"
#include "server/core/understand/solvers/p3p.h"

namespace marrt {

AbsolutePoseEstimator::AbsolutePoseEstimator(std::span<const Eigen::Vector3d> points_world,
                                             std::span<const Eigen::Vector2d> xy,
                                             const AbsolutePoseRefinerOptions& refiner)
    : points_world_(points_world), xy_(xy), refiner_(refiner) {
  CHECK_EQ(points_world.size(), xy.size());
}

void AbsolutePoseEstimator::Estimate(std::span<const int> sample, std::vector<Model>* models) const {
  CHECK_EQ(static_cast<int>(sample.size()), kMinSampleSize);
  std::array<Eigen::Vector3d, 3> bearings, points;
  for (int k = 0; k < 3; ++k) {
    bearings[k] = xy_[sample[k]].homogeneous();
    points[k] = points_world_[sample[k]];
  }
  P3pSolutions solutions;
  const int n = SolveP3p(bearings, points, &solutions);
  models->assign(solutions.begin(), solutions.begin() + n);
}

double AbsolutePoseEstimator::SquaredResidual(const Model& cam_from_world, int observation) const {
  return ReprojectionSquaredError(cam_from_world, points_world_[observation], xy_[observation]);
}

bool AbsolutePoseEstimator::Refine(std::span<const int> inliers, Model* cam_from_world) const {
  if (inliers.size() < 3) return false;
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector2d> xy;
  points.reserve(inliers.size());
  xy.reserve(inliers.size());
  for (int i : inliers) {
    points.push_back(points_world_[i]);
    xy.push_back(xy_[i]);
  }
  return RefineAbsolutePose(points, xy, refiner_, cam_from_world);
}

}  // namespace marrt
