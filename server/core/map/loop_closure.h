// Closing a detected loop (beyond the thesis; after ORB-SLAM's loop correction): the keyframes
// after the place first mapped are corrected by a Sim(3) pose graph (pose_graph.h) — edges
// between consecutive keyframes and between covisible ones as the map had them, and from the
// query and its covisible keyframes to the old keyframe as the loop (loop_detector.h) says
// they are — so that the loop's error in pose and scale is spread along it. Every point then
// moves with the oldest keyframe that describes it, and the query's points that are old points
// seen again are merged into them: the map is one again where the loop meets, and a global
// bundle adjustment can then refine it all on the merged observations (GlobalBundleWindow; the
// pipeline runs it as a second step, loop_closer.h). Everything happens on a copy of the map,
// off the tracking thread; the result says where every keyframe and point went and how the
// world moved under each keyframe (anchors and poses a client holds follow that).
// Complexity: O(I·E) for the pose graph, O(K·P²) to count the covisibility for P points seen by
// up to K keyframes each.
#pragma once

#include <cstdint>
#include <unordered_map>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "server/core/map/local_bundle_adjuster.h"
#include "server/core/map/loop_detector.h"
#include "server/core/map/map.h"
#include "server/core/map/pose_graph.h"
#include "server/core/util/sim3.h"

namespace marrt {

struct LoopClosureOptions {
  PoseGraphOptions pose_graph;
  // Keyframes sharing this many points get a covisibility edge in the pose graph.
  int covisibility_edge_points = 30;
  absl::Status Check() const;
};

struct LoopClosure {
  bool usable = false;
  LoopCandidate loop;
  // Where the keyframes and the points keyframes describe are now (ids of the map closed).
  std::unordered_map<uint64_t, Rigid3d> keyframe_cam_from_world;
  std::unordered_map<uint64_t, Eigen::Vector3d> points_world;
  std::vector<std::pair<uint64_t, uint64_t>> merged;  // (point gone, the point it became)
  // How the world moved under each keyframe: new_world_from_old_world, a point it saw at x is at
  // that * x now. The newest keyframe's carries what tracking added since the copy was taken.
  std::unordered_map<uint64_t, Sim3d> new_from_old_world;
  uint64_t newest_keyframe = 0;
  // The loop's error at the query keyframe before closing: its position error in map units (the
  // distance between its drifted and its corrected camera centre), orientation (degrees) and
  // the scale drift (old unit / drifted unit).
  double drift_position = 0.0, drift_deg = 0.0, drift_scale = 1.0;
  double pose_graph_initial_cost = 0.0, pose_graph_final_cost = 0.0;
  int64_t micros = 0;
};

// Closes `loop` on `map` (the copy is changed: it becomes the closed map).
LoopClosure CloseLoop(Map* map, const LoopCandidate& loop, const LoopClosureOptions& options);

// The whole map as one bundle (local_bundle_adjuster.h's window over every keyframe), the two
// oldest keyframes holding the gauge; `options` gives the solver's settings.
std::optional<BundleProblem> GlobalBundleWindow(const Map& map, const LocalBundleAdjusterOptions& options,
                                                double focal_px);

}  // namespace marrt
