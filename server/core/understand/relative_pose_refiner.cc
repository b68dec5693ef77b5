#include "server/core/understand/relative_pose_refiner.h"
#include "server/core/understand/solvers/dense_pose_solve.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <cmath>

#include "server/core/util/field_error.h"

namespace marrt {
namespace {

// Sampson residual of x_cur^T E x_ref with E = [t]x R.
template <typename T>
T Sampson(const T* q_wxyz, const T* t, const Eigen::Vector2d& ref, const Eigen::Vector2d& cur) {
  const T x1[3] = {T(ref.x()), T(ref.y()), T(1)};
  T rx1[3];
  ceres::UnitQuaternionRotatePoint(q_wxyz, x1, rx1);
  // E x1 = t x (R x1)
  const T ex1[3] = {t[1] * rx1[2] - t[2] * rx1[1], t[2] * rx1[0] - t[0] * rx1[2], t[0] * rx1[1] - t[1] * rx1[0]};
  const T x2[3] = {T(cur.x()), T(cur.y()), T(1)};
  // E^T x2 = R^T (x2 x t)... computed as R^T (t x x2) with a sign: (E^T x2) = -R^T [t]x x2.
  const T tx2[3] = {t[1] * x2[2] - t[2] * x2[1], t[2] * x2[0] - t[0] * x2[2], t[0] * x2[1] - t[1] * x2[0]};
  const T q_inv[4] = {q_wxyz[0], -q_wxyz[1], -q_wxyz[2], -q_wxyz[3]};
  T etx2[3];
  ceres::UnitQuaternionRotatePoint(q_inv, tx2, etx2);
  const T num = x2[0] * ex1[0] + x2[1] * ex1[1] + x2[2] * ex1[2];
  const T den = ex1[0] * ex1[0] + ex1[1] * ex1[1] + etx2[0] * etx2[0] + etx2[1] * etx2[1];
  return num / ceres::sqrt(den + T(1e-30));
}

struct SampsonCost {
  Eigen::Vector2d ref, cur;
  template <typename T>
  bool operator()(const T* q, const T* t, T* residual) const {
    residual[0] = Sampson(q, t, ref, cur);
    return true;
  }
};

}  // namespace

absl::Status RelativePoseRefinerOptions::Check() const {
  if (!(loss_scale > 0.0)) return InvalidField("refiner.loss_scale", "must be positive");
  if (max_iterations < 1) return InvalidField("refiner.max_iterations", "must be at least 1");
  return absl::OkStatus();
}

double SampsonError(const Rigid3d& cur_from_ref, const Eigen::Vector2d& ref, const Eigen::Vector2d& cur) {
  const Eigen::Quaterniond& q = cur_from_ref.rotation;
  const double qw[4] = {q.w(), q.x(), q.y(), q.z()};
  return std::abs(Sampson(qw, cur_from_ref.translation.data(), ref, cur));
}

bool RefineRelativePose(const std::vector<Eigen::Vector2d>& ref, const std::vector<Eigen::Vector2d>& cur,
                        const RelativePoseRefinerOptions& options, Rigid3d* cur_from_ref) {
  if (ref.size() != cur.size() || ref.size() < 6) return false;
  const Eigen::Quaterniond q0 = cur_from_ref->rotation.normalized();
  double q[4] = {q0.w(), q0.x(), q0.y(), q0.z()};
  Eigen::Vector3d t = cur_from_ref->translation.normalized();
  ceres::Problem problem;
  for (size_t i = 0; i < ref.size(); ++i) {
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<SampsonCost, 1, 4, 3>(new SampsonCost{ref[i], cur[i]}),
                             new ceres::CauchyLoss(options.loss_scale), q, t.data());
  }
  problem.SetManifold(q, new ceres::QuaternionManifold());
  problem.SetManifold(t.data(), new ceres::SphereManifold<3>());
  if (!SolveDensePoseProblem(&problem, options.max_iterations)) return false;
  const Eigen::Quaterniond refined(q[0], q[1], q[2], q[3]);
  if (!refined.coeffs().allFinite() || !t.allFinite()) return false;
  *cur_from_ref = Rigid3d(refined.normalized(), t.normalized());
  return true;
}

}  // namespace marrt
