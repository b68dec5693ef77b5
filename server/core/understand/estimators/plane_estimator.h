// A plane through 3-D points as a model for the Scene Understander's robust schemes (thesis
// 4.4.3–4.4.5 applied to the map): dominant planes among map points — the ground under the camera
// for the metric scale calibration (SCal, thesis 4.1) and the surfaces anchors are placed on
// (Register, thesis 4.5). A model is (n, d) with ‖n‖ = 1 and the plane {X : n·X + d = 0}; the
// residual is the squared point-to-plane distance, in the points' units. Estimate spans the
// plane of three points (none when they are collinear); Refine is the total least-squares plane
// of the inliers (the normal is the smallest principal direction of their scatter).
//
// Complexity: Estimate and SquaredResidual O(1); Refine O(I) for I inliers.
#pragma once

#include <span>
#include <vector>

#include <Eigen/Core>

namespace marrt {

struct Plane3d {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // unit
  double offset = 0.0;                                // n·X + offset = 0

  double SignedDistance(const Eigen::Vector3d& x) const { return normal.dot(x) + offset; }
};

class PlaneEstimator {
 public:
  using Model = Plane3d;
  static constexpr int kMinSampleSize = 3;

  // Views `points`: they must outlive the estimator.
  explicit PlaneEstimator(std::span<const Eigen::Vector3d> points) : points_(points) {}

  int NumObservations() const { return static_cast<int>(points_.size()); }
  void Estimate(std::span<const int> sample, std::vector<Model>* models) const;
  double SquaredResidual(const Model& plane, int observation) const {
    const double d = plane.SignedDistance(points_[observation]);
    return d * d;
  }
  // False (plane unchanged) for fewer than three inliers or a degenerate (collinear) scatter.
  bool Refine(std::span<const int> inliers, Model* plane) const;

 private:
  std::span<const Eigen::Vector3d> points_;
};

}  // namespace marrt
