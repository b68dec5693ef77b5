// Validation of client correspondences before the Scene Understander estimates from them
// (thesis 4.4; the "bad and degenerate input"): mismatched sizes, fewer observations than
// the minimal set, NaN or infinite coordinates are bad client data (kInvalidArgument naming the
// field); repeated or collinear points — data that cannot determine the model — are
// kFailedPrecondition, also naming the field. Minimal solvers themselves only return "no solution"
// on a degenerate sample, since they run in the inner loop; this is the one place that explains.
//
// Complexity: O(N log N) (duplicates are found by sorting).
#pragma once

#include <span>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "absl/strings/string_view.h"

namespace marrt {

// Two-view correspondences ref[i] ↔ cur[i] in normalised image coordinates, for a model needing
// `min_count` of them (5 for E, 8 for F, 4 for H). Checks, in order: equal sizes, at least
// `min_count`, finite coordinates, at least `min_count` distinct correspondences, and (for
// min_count ≥ 4) points that are not all collinear in either view. `field` prefixes the messages.
absl::Status CheckTwoViewCorrespondences(std::span<const Eigen::Vector2d> ref, std::span<const Eigen::Vector2d> cur,
                                         int min_count, absl::string_view field = "correspondences");

// 2D–3D correspondences for absolute pose (P3P needs 3, a unique pose 4): equal sizes, at least
// `min_count`, finite, at least `min_count` distinct, world points not all collinear.
absl::Status CheckAbsolutePoseCorrespondences(std::span<const Eigen::Vector3d> points_world,
                                              std::span<const Eigen::Vector2d> xy, int min_count,
                                              absl::string_view field = "correspondences");

}  // namespace marrt
