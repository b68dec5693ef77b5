#include "server/core/understand/solvers/absolute_pose_refiner.h"

#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>

#include "server/core/util/field_error.h"

namespace marrt {
namespace {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

// Points that cross behind the camera during the iterations are not divided by ~0 (as
// reprojection_residual.h does for the bundle adjustment).
constexpr double kMinDepth = 1e-9;

// The robust cost of `pose`: sum of c² log(1 + |r|² / c²) over the normalised residuals r.
double Cost(std::span<const Eigen::Vector3d> points_world, std::span<const Eigen::Vector2d> xy,
            const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation, double c2) {
  double cost = 0.0;
  for (size_t i = 0; i < xy.size(); ++i) {
    const Eigen::Vector3d x = rotation * points_world[i] + translation;
    const double z = std::max(x.z(), kMinDepth);
    const double s = (x.head<2>() / z - xy[i]).squaredNorm();
    cost += c2 * std::log1p(s / c2);
  }
  return cost;
}

// The Gauss–Newton normal equations of the reweighted problem (weight ρ'(s) = 1 / (1 + s / c²))
// for a left perturbation exp(δ) · pose, δ = (ω, v); returns the cost at `pose`.
double Linearize(std::span<const Eigen::Vector3d> points_world, std::span<const Eigen::Vector2d> xy,
                 const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation, double c2, Matrix6d* hessian,
                 Vector6d* gradient) {
  hessian->setZero();
  gradient->setZero();
  double cost = 0.0;
  for (size_t i = 0; i < xy.size(); ++i) {
    const Eigen::Vector3d x = rotation * points_world[i] + translation;
    const double z = std::max(x.z(), kMinDepth);
    const double u = x.x() / z, v = x.y() / z;
    const Eigen::Vector2d r(u - xy[i].x(), v - xy[i].y());
    const double s = r.squaredNorm();
    cost += c2 * std::log1p(s / c2);
    if (x.z() <= kMinDepth) continue;  // no useful derivative behind the camera
    const double w = 1.0 / (1.0 + s / c2);
    const double a = 1.0 / z;
    Eigen::Matrix<double, 2, 6> j;
    j << -u * v, 1.0 + u * u, -v, a, 0.0, -u * a,  //
        -1.0 - v * v, u * v, u, 0.0, a, -v * a;
    hessian->selfadjointView<Eigen::Lower>().rankUpdate(j.transpose(), w);
    gradient->noalias() += w * j.transpose() * r;
  }
  *hessian = hessian->selfadjointView<Eigen::Lower>();
  return cost;
}

}  // namespace

absl::Status AbsolutePoseRefinerOptions::Check() const {
  if (!(loss_scale > 0.0)) return InvalidField("absolute_pose_refiner.loss_scale", "must be positive");
  if (max_iterations < 1) return InvalidField("absolute_pose_refiner.max_iterations", "must be at least 1");
  return absl::OkStatus();
}

bool RefineAbsolutePose(std::span<const Eigen::Vector3d> points_world, std::span<const Eigen::Vector2d> xy,
                        const AbsolutePoseRefinerOptions& options, Rigid3d* cam_from_world) {
  if (points_world.size() != xy.size() || xy.size() < 3 || !options.Check().ok()) return false;
  const double c2 = options.loss_scale * options.loss_scale;
  Eigen::Matrix3d rotation = cam_from_world->rotation.normalized().toRotationMatrix();
  Eigen::Vector3d translation = cam_from_world->translation;
  if (!rotation.allFinite() || !translation.allFinite()) return false;
  Matrix6d hessian;
  Vector6d gradient;
  double cost = Linearize(points_world, xy, rotation, translation, c2, &hessian, &gradient);
  double lambda = 1e-4;
  for (int iteration = 0; iteration < options.max_iterations; ++iteration) {
    Matrix6d damped = hessian;
    damped.diagonal() += lambda * hessian.diagonal().cwiseMax(1e-12);
    const Vector6d delta = damped.ldlt().solve(-gradient);
    if (!delta.allFinite()) return false;
    const Eigen::Vector3d omega = delta.head<3>();
    const double angle = omega.norm();
    const Eigen::Matrix3d step =
        angle > 0.0 ? Eigen::AngleAxisd(angle, omega / angle).toRotationMatrix() : Eigen::Matrix3d::Identity();
    const Eigen::Matrix3d candidate_rotation = step * rotation;
    const Eigen::Vector3d candidate_translation = step * translation + delta.tail<3>();
    const double candidate_cost = Cost(points_world, xy, candidate_rotation, candidate_translation, c2);
    if (candidate_cost < cost) {
      const double decrease = cost - candidate_cost;
      rotation = candidate_rotation;
      translation = candidate_translation;
      lambda = std::max(lambda * 0.1, 1e-12);
      if (decrease <= 1e-10 * cost || delta.norm() < 1e-12) break;  // converged
      cost = Linearize(points_world, xy, rotation, translation, c2, &hessian, &gradient);
    } else {
      lambda *= 10.0;
      if (lambda > 1e8) break;  // no step lowers the cost: at the minimum, to precision
    }
  }
  const Eigen::Quaterniond refined(rotation);
  if (!refined.coeffs().allFinite() || !translation.allFinite()) return false;
  *cam_from_world = Rigid3d(refined.normalized(), translation);
  return true;
}

}  // namespace marrt
