// Two-view triangulation for the Scene Understander (thesis 4.4.6, PosEst's cheirality test, and
// map growth): linear (DLT, inhomogeneous least squares) triangulation of one point from two calibrated views, with the
// checks that decide whether the point is trustworthy — positive depth in both views, reprojection error, and the
// parallax angle between the two viewing rays. O(1) per point.
#pragma once

#include <optional>

#include <Eigen/Core>

#include "server/core/util/rigid3.h"

namespace marrt {

// Triangulates the point seen at normalised image coordinates xy1 (view 1) and xy2 (view 2).
// Returns nullopt when the linear system is degenerate.
std::optional<Eigen::Vector3d> TriangulateDlt(const Rigid3d& cam1_from_world, const Rigid3d& cam2_from_world,
                                              const Eigen::Vector2d& xy1, const Eigen::Vector2d& xy2);

// Angle between the rays from the two camera centres to `point_world`, degrees.
double ParallaxAngleDeg(const Rigid3d& cam1_from_world, const Rigid3d& cam2_from_world,
                        const Eigen::Vector3d& point_world);

struct TriangulationChecks {
  double min_parallax_deg = 1.0;
  // Reprojection error bound, in normalised units (pixels / focal length).
  double max_reprojection_norm = 2.0 / 500.0;
};

// Triangulates and checks; nullopt when any check fails.
std::optional<Eigen::Vector3d> TriangulateChecked(const Rigid3d& cam1_from_world, const Rigid3d& cam2_from_world,
                                                  const Eigen::Vector2d& xy1, const Eigen::Vector2d& xy2,
                                                  const TriangulationChecks& checks);

}  // namespace marrt
