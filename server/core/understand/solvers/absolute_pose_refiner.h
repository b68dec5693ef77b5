// Non-minimal refinement of an absolute pose (thesis 4.4.4, Solver: Levenberg–Marquardt): the
// camera pose cam_from_world polished on all the inlier 2D–3D correspondences of a P3P hypothesis
// by minimising their reprojection error in normalised image units under a robust (Cauchy) loss.
// The relative-pose counterpart (Sampson error) is relative_pose_refiner.h.
//
// Solved by a Levenberg–Marquardt of its own on the 6-DoF pose (left perturbations, the Cauchy
// loss by iterative reweighting, 6×6 normal equations), as PoseLib does: the same minimum as
// Ceres reaches, without building a Ceres problem per call (tracking refines every frame, up to
// three times; with Ceres the problem set-up cost more than the solve). Complexity: O(I·N) for
// I iterations and N correspondences.
#pragma once

#include <span>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "server/core/util/rigid3.h"

namespace marrt {

struct AbsolutePoseRefinerOptions {
  // Scale of the Cauchy loss, in normalised units (pixels / focal length).
  double loss_scale = 1.0 / 500.0;
  int max_iterations = 25;
  absl::Status Check() const;
};

// Refines `cam_from_world` from world points and their normalised observations (at least 3).
// Returns false and leaves it unchanged when the refinement fails or leaves a non-finite pose.
bool RefineAbsolutePose(std::span<const Eigen::Vector3d> points_world, std::span<const Eigen::Vector2d> xy,
                        const AbsolutePoseRefinerOptions& options, Rigid3d* cam_from_world);

}  // namespace marrt
