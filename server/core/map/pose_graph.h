// Pose-graph optimisation for loop closure (beyond the thesis; Strasdat et al., "Scale
// drift-aware large scale monocular SLAM", RSS 2010, as ORB-SLAM uses it): the keyframes are
// nodes, each a similarity cam_from_world (a monocular map drifts in scale as well as in pose);
// the edges are measured relative similarities — between consecutive and covisible keyframes
// as the map had them before the loop, and the loop's own from the place recognised — and
// Levenberg–Marquardt (Ceres) spreads the loop's error over the nodes that are not fixed. The
// residual of an edge i -> j with measurement M (j_from_i) is the similarity
// E = M⁻¹ · S_j · S_i⁻¹ as (angle-axis of its rotation, its translation / the edge length scale,
// log of its scale), each weighted by the edge's weight.
// Complexity: O(I·E) for I iterations and E edges (sparse normal equations over N nodes).
#pragma once

#include <vector>

#include "absl/status/status.h"
#include "server/core/util/sim3.h"

namespace marrt {

struct PoseGraphOptions {
  int max_iterations = 50;
  // The translation residuals are divided by this length (0: the median length of the measured
  // edges' translations), so that they weigh about as much as the rotations.
  double length_scale = 0.0;
  absl::Status Check() const;
};

struct PoseGraphEdge {
  int from = 0, to = 0;  // node indices
  Sim3d to_from_from;    // the measured S_to · S_from⁻¹
  double weight = 1.0;
};

struct PoseGraphResult {
  bool usable = false;
  std::vector<Sim3d> cam_from_world;  // per node
  double initial_cost = 0.0, final_cost = 0.0;
  int iterations = 0;
};

// Optimises `cam_from_world` (one similarity per node; `fixed` nodes stay) over `edges`.
PoseGraphResult OptimizePoseGraph(const std::vector<Sim3d>& cam_from_world, const std::vector<bool>& fixed,
                                  const std::vector<PoseGraphEdge>& edges, const PoseGraphOptions& options);

}  // namespace marrt
