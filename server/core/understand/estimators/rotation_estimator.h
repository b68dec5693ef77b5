// The pure-rotation estimator of the Scene Understander (thesis 4.4.3–4.4.5 applied to a camera
// that turns without moving: HyGe's 2-point hypotheses, HypE's transfer residual), implementing
// the RobustEstimator / RefinableEstimator concept of estimator.h. Before a map exists, a
// rotation that explains every track means there is no parallax to triangulate from, and it is
// the camera's motion: the tracker reports it as a ROTATION_ONLY pose (rotation_only_tracker.h).
//
// Observations are correspondences ref[i] ↔ cur[i] in normalised image coordinates; a model is
// the rotation with cur ~ R·(ref, 1). A 2-correspondence sample gives the rotation aligning the
// two pairs of unit bearings (Kabsch/Horn: the SVD of Σ cur·refᵀ, determinant fixed to +1).
// The residual is the transfer error ‖cur − π(R·(ref, 1))‖² in normalised units; a bearing
// turned behind the camera scores infinitely far. Refine re-solves Kabsch on all the inliers.
//
// Complexity: Estimate O(1), SquaredResidual O(1), Refine O(N).
#pragma once

#include <span>
#include <vector>

#include <Eigen/Core>

namespace marrt {

struct RotationModel {
  Eigen::Matrix3d cur_from_ref = Eigen::Matrix3d::Identity();
};

class RotationEstimator {
 public:
  using Model = RotationModel;
  static constexpr int kMinSampleSize = 2;

  // Views `ref` and `cur` (equal sizes): they must outlive the estimator.
  RotationEstimator(std::span<const Eigen::Vector2d> ref, std::span<const Eigen::Vector2d> cur);

  int NumObservations() const { return static_cast<int>(ref_.size()); }

  // Replaces `models` with the rotation of the 2-correspondence sample (none when the two
  // bearings are parallel in either view).
  void Estimate(std::span<const int> sample, std::vector<Model>* models) const;

  double SquaredResidual(const Model& model, int observation) const;

  // The least-squares rotation of all the inliers (at least two); false leaves it unchanged.
  bool Refine(std::span<const int> inliers, Model* model) const;

 private:
  std::span<const Eigen::Vector2d> ref_, cur_;
};

// The rotation R minimising Σ‖cur_k − R·ref_k‖² over unit bearings (Kabsch); false when the
// bearings do not fix it (fewer than two independent directions).
bool AlignBearings(std::span<const Eigen::Vector3d> ref, std::span<const Eigen::Vector3d> cur,
                   Eigen::Matrix3d* cur_from_ref);

}  // namespace marrt
