// The residuals of the Hypotheses Evaluator (thesis 4.4.5, HypE; 5.4.5): how far one observation
// is from a hypothesis, squared, in the units of the observations (normalised image coordinates
// for the two-view models and for absolute pose, so thresholds are pixels / focal length). They are
// evaluated once per hypothesis × observation test — the inner loop of every robust scheme — so
// they are inline and allocation-free. Complexity: O(1) each.
//
//   Sampson: the first-order approximation of the squared geometric distance of a correspondence
//     to the variety x2ᵀ·F·x1 = 0 (Hartley & Zisserman, "Multiple View Geometry", 2nd ed., 11.4.3).
//   Symmetric epipolar: squared distances of each point to the other's epipolar line, summed.
//   Symmetric transfer: ‖x2 − H·x1‖² + ‖x1 − H⁻¹·x2‖² (H&Z 4.2.2), and a quarter of it as the
//     correspondence's squared correction, comparable with Sampson.
//   Reprojection: ‖π(cam_from_world·X) − x‖², with a fixed large value behind the camera.
#pragma once

#include <cmath>
#include <limits>

#include <Eigen/Core>

#include "server/core/util/rigid3.h"

namespace marrt {

// Squared residual of a point behind the camera (or a transfer through infinity): far beyond any
// inlier threshold in normalised units, and finite so that sums of costs stay finite.
inline constexpr double kInvalidSquaredResidual = 1e4;

// Squared Sampson distance of (x1, x2) to x2ᵀ·M·x1 = 0, for M an essential or fundamental matrix.
inline double SampsonSquaredError(const Eigen::Matrix3d& m, const Eigen::Vector2d& x1, const Eigen::Vector2d& x2) {
  const Eigen::Vector3d mx1 = m * x1.homogeneous();
  const Eigen::Vector3d mtx2 = m.transpose() * x2.homogeneous();
  const double c = x2.homogeneous().dot(mx1);
  const double den = mx1.head<2>().squaredNorm() + mtx2.head<2>().squaredNorm();
  if (!(den > 0.0)) return c == 0.0 ? 0.0 : kInvalidSquaredResidual;
  return std::min(c * c / den, kInvalidSquaredResidual);
}

// Squared distances of x2 to the epipolar line M·x1 and of x1 to Mᵀ·x2, summed.
inline double SymmetricEpipolarSquaredError(const Eigen::Matrix3d& m, const Eigen::Vector2d& x1,
                                            const Eigen::Vector2d& x2) {
  const Eigen::Vector3d mx1 = m * x1.homogeneous();
  const Eigen::Vector3d mtx2 = m.transpose() * x2.homogeneous();
  const double c = x2.homogeneous().dot(mx1);
  const double d1 = mx1.head<2>().squaredNorm(), d2 = mtx2.head<2>().squaredNorm();
  if (!(d1 > 0.0) || !(d2 > 0.0)) return c == 0.0 ? 0.0 : kInvalidSquaredResidual;
  return std::min(c * c * (1.0 / d1 + 1.0 / d2), kInvalidSquaredResidual);
}

// ‖x2 − π(H·x1)‖² + ‖x1 − π(H⁻¹·x2)‖², with `h_inv` = H⁻¹ (precomputed once per hypothesis).
inline double SymmetricTransferSquaredError(const Eigen::Matrix3d& h, const Eigen::Matrix3d& h_inv,
                                            const Eigen::Vector2d& x1, const Eigen::Vector2d& x2) {
  const Eigen::Vector3d hx1 = h * x1.homogeneous();
  const Eigen::Vector3d hix2 = h_inv * x2.homogeneous();
  if (hx1.z() == 0.0 || hix2.z() == 0.0) return kInvalidSquaredResidual;
  const double e = (hx1.hnormalized() - x2).squaredNorm() + (hix2.hnormalized() - x1).squaredNorm();
  return std::isfinite(e) ? std::min(e, kInvalidSquaredResidual) : kInvalidSquaredResidual;
}

// The symmetric transfer error as the squared correction of the correspondence (the distance in
// (x1, x2) space to the model, which the squared Sampson distance approximates for E and F): a
// quarter of it, exact where H is locally a unit-scale map and the correction splits evenly
// between the images. Model selection and the Pose Estimator use it so that one threshold and one
// noise level serve E and H alike.
// That correction has two degrees of freedom where the epipolar one has one: a squared inlier
// threshold chosen for E gives H the same confidence when multiplied by χ²₂(0.95) / χ²₁(0.95).
inline constexpr double kHomographyThresholdScale2 = 5.991 / 3.841;

inline double HomographyCorrectionSquaredError(const Eigen::Matrix3d& h, const Eigen::Matrix3d& h_inv,
                                               const Eigen::Vector2d& x1, const Eigen::Vector2d& x2) {
  return 0.25 * SymmetricTransferSquaredError(h, h_inv, x1, x2);
}

// ‖π(cam_from_world·X) − xy‖²; kInvalidSquaredResidual for a point not in front of the camera.
inline double ReprojectionSquaredError(const Rigid3d& cam_from_world, const Eigen::Vector3d& point_world,
                                       const Eigen::Vector2d& xy) {
  const Eigen::Vector3d c = cam_from_world * point_world;
  if (!(c.z() > 0.0)) return kInvalidSquaredResidual;
  return std::min((c.head<2>() / c.z() - xy).squaredNorm(), kInvalidSquaredResidual);
}

}  // namespace marrt
