// Closed-form similarity alignment of two corresponding point sets (Umeyama, "Least-squares
// estimation of transformation parameters between two point patterns", PAMI 13(4), 1991).
// The evaluator uses it to bring an estimated trajectory, whose world frame and (for monocular
// SfM) scale are arbitrary, onto the ground truth before measuring errors. O(n) in the number of
// points plus one 3x3 SVD.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace marrt::eval {

// A similarity dst_from_src: x_dst = scale * rotation * x_src + translation.
struct Sim3d {
  double scale = 1.0;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Eigen::Vector3d operator*(const Eigen::Vector3d& x_src) const { return scale * (rotation * x_src) + translation; }
};

struct UmeyamaOptions {
  // false: scale is fixed to 1 and the result is a rigid SE(3) transform.
  bool estimate_scale = true;
  // Collinear (or, without scale, coincident) sets fix every aligned point but not the rotation
  // about their line: a straight dolly shot is such a trajectory. true accepts them and returns
  // one of the equally good rotations; false (the default) reports them as degenerate.
  bool allow_non_unique_rotation = false;

  absl::Status Check() const { return absl::OkStatus(); }
};

// Least-squares dst_from_src minimising sum |dst_i - S * src_i|^2. Always a proper rotation
// (det +1), also when the best orthogonal fit would be a reflection. Errors (InvalidArgument):
// sizes differ, fewer than 3 points, a non-finite coordinate, or a degenerate set (all points
// coincident, or collinear unless allowed).
absl::StatusOr<Sim3d> UmeyamaAlign(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                                   const UmeyamaOptions& options);

inline absl::StatusOr<Sim3d> UmeyamaAlign(const std::vector<Eigen::Vector3d>& src,
                                          const std::vector<Eigen::Vector3d>& dst, bool estimate_scale) {
  UmeyamaOptions options;
  options.estimate_scale = estimate_scale;
  return UmeyamaAlign(src, dst, options);
}

}  // namespace marrt::eval
