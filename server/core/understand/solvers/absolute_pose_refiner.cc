#include "server/core/understand/solvers/absolute_pose_refiner.h"
#include "server/core/understand/solvers/dense_pose_solve.h"
#include "server/core/understand/solvers/reprojection_residual.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include "server/core/util/field_error.h"

namespace marrt {
namespace {

struct ReprojectionCost {
  Eigen::Vector3d point;
  Eigen::Vector2d xy;
  template <typename T>
  bool operator()(const T* q_wxyz, const T* t, T* residual) const {
    const T x[3] = {T(point.x()), T(point.y()), T(point.z())};
    ReprojectionResidual(q_wxyz, t, x, xy, residual);
    return true;
  }
};

}  // namespace

absl::Status AbsolutePoseRefinerOptions::Check() const {
  if (!(loss_scale > 0.0)) return InvalidField("absolute_pose_refiner.loss_scale", "must be positive");
  if (max_iterations < 1) return InvalidField("absolute_pose_refiner.max_iterations", "must be at least 1");
  return absl::OkStatus();
}

bool RefineAbsolutePose(std::span<const Eigen::Vector3d> points_world, std::span<const Eigen::Vector2d> xy,
                        const AbsolutePoseRefinerOptions& options, Rigid3d* cam_from_world) {
  if (points_world.size() != xy.size() || xy.size() < 3) return false;
  const Eigen::Quaterniond q0 = cam_from_world->rotation.normalized();
  double q[4] = {q0.w(), q0.x(), q0.y(), q0.z()};
  Eigen::Vector3d t = cam_from_world->translation;
  ceres::Problem problem;
  for (size_t i = 0; i < xy.size(); ++i) {
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<ReprojectionCost, 2, 4, 3>(new ReprojectionCost{points_world[i], xy[i]}),
        new ceres::CauchyLoss(options.loss_scale), q, t.data());
  }
  problem.SetManifold(q, new ceres::QuaternionManifold());
  if (!SolveDensePoseProblem(&problem, options.max_iterations)) return false;
  const Eigen::Quaterniond refined(q[0], q[1], q[2], q[3]);
  if (!refined.coeffs().allFinite() || !t.allFinite()) return false;
  *cam_from_world = Rigid3d(refined.normalized(), t);
  return true;
}

}  // namespace marrt
