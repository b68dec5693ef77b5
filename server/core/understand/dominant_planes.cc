#include "server/core/understand/dominant_planes.h"

#include <Eigen/Eigenvalues>

#include "server/core/understand/ransac.h"

namespace marrt {

std::vector<DominantPlane> FindDominantPlanes(std::span<const Eigen::Vector3d> points,
                                              const DominantPlaneOptions& options) {
  std::vector<DominantPlane> planes;
  std::vector<int> remaining(points.size());
  for (size_t i = 0; i < points.size(); ++i) remaining[i] = static_cast<int>(i);
  for (int round = 0; round < options.max_planes && static_cast<int>(remaining.size()) >= options.min_points; ++round) {
    std::vector<Eigen::Vector3d> subset;
    subset.reserve(remaining.size());
    for (int i : remaining) subset.push_back(points[i]);
    const PlaneEstimator estimator(subset);
    RansacOptions ransac;
    ransac.robust.evaluator.inlier_threshold = options.inlier_band;
    ransac.robust.min_inliers = options.min_points;
    ransac.robust.seed = options.seed + round;
    ransac.max_iterations = options.ransac_iterations;
    const absl::StatusOr<RobustReport<Plane3d>> report = Ransac<PlaneEstimator>(ransac).Estimate(estimator);
    if (!report.ok() || !report->success) break;
    DominantPlane found;
    found.plane = report->model;
    std::vector<int> rest;
    size_t k = 0;
    for (size_t j = 0; j < remaining.size(); ++j) {
      if (k < report->inliers.size() && report->inliers[k] == static_cast<int>(j)) {
        found.inliers.push_back(remaining[j]);
        ++k;
      } else {
        rest.push_back(remaining[j]);
      }
    }
    planes.push_back(std::move(found));
    remaining = std::move(rest);
  }
  return planes;
}

bool SpreadsInTwoDirections(std::span<const Eigen::Vector3d> points, const std::vector<int>& inliers) {
  if (inliers.size() < 3) return false;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int i : inliers) mean += points[i];
  mean /= static_cast<double>(inliers.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (int i : inliers) scatter += (points[i] - mean) * (points[i] - mean).transpose();
  const Eigen::Vector3d eigen = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter).eigenvalues();  // ascending
  return eigen(1) >= 0.01 * eigen(2);  // extents are square roots: 1/10 of the first
}

}  // namespace marrt
