#include "server/core/map/loop_closure.h"

#include <algorithm>
#include <map>

#include <glog/logging.h>

#include "server/core/util/field_error.h"
#include "server/core/util/status_macros.h"
#include "server/core/util/timing.h"

namespace marrt {
namespace {

double AngleDeg(const Eigen::Quaterniond& q) { return Eigen::AngleAxisd(q.normalized()).angle() * 180.0 / M_PI; }

}  // namespace

absl::Status LoopClosureOptions::Check() const {
  MARRT_RETURN_IF_ERROR(pose_graph.Check());
  if (covisibility_edge_points < 1) return InvalidField("covisibility_edge_points", "must be positive");
  return absl::OkStatus();
}

std::optional<BundleProblem> GlobalBundleWindow(const Map& map, const LocalBundleAdjusterOptions& options,
                                                double focal_px) {
  LocalBundleAdjusterOptions all = options;
  all.window_keyframes = std::max(3, static_cast<int>(map.keyframes().size()));
  all.fixed_keyframes = 2;
  return LocalBundleWindow(map, all, focal_px);
}

LoopClosure CloseLoop(Map* map, const LoopCandidate& loop, const LoopClosureOptions& options) {
  CHECK(options.Check().ok()) << options.Check();
  const Stopwatch clock;
  LoopClosure out;
  out.loop = loop;
  const std::deque<Keyframe>& keyframes = map->keyframes();
  const int n = static_cast<int>(keyframes.size());
  std::unordered_map<uint64_t, int> index_of;
  for (int i = 0; i < n; ++i) index_of[keyframes[i].id] = i;
  if (!index_of.count(loop.query_keyframe) || !index_of.count(loop.matched_keyframe) || n < 2) return out;
  const int query = index_of.at(loop.query_keyframe), matched = index_of.at(loop.matched_keyframe);
  out.newest_keyframe = keyframes.back().id;

  // Nodes: every keyframe; those up to the old place stay.
  std::vector<Sim3d> before(n);
  std::vector<bool> fixed(n);
  for (int i = 0; i < n; ++i) {
    before[i] = Sim3d(keyframes[i].cam_from_world);
    fixed[i] = keyframes[i].id <= loop.matched_keyframe;
  }
  // Covisibility: the points each pair of keyframes shares.
  std::unordered_map<uint64_t, std::vector<int>> seen_by;
  for (int i = 0; i < n; ++i) {
    for (uint64_t id : keyframes[i].point_ids) {
      std::vector<int>& list = seen_by[id];
      if (list.empty() || list.back() != i) list.push_back(i);
    }
  }
  std::map<std::pair<int, int>, int> shared;
  for (const auto& [id, list] : seen_by) {
    for (size_t a = 0; a < list.size(); ++a) {
      for (size_t b = a + 1; b < list.size(); ++b) ++shared[{list[a], list[b]}];
    }
  }
  std::vector<PoseGraphEdge> edges;
  auto measured = [&](int from, int to) { return before[to] * before[from].Inverse(); };
  for (int i = 1; i < n; ++i) edges.push_back({i - 1, i, measured(i - 1, i), 1.0});
  std::vector<int> query_side = {query};
  for (const auto& [pair, count] : shared) {
    if (count < options.covisibility_edge_points) continue;
    if (pair.second != pair.first + 1)
      edges.push_back({pair.first, pair.second, measured(pair.first, pair.second), 1.0});
    if (pair.first == query && !fixed[pair.second]) query_side.push_back(pair.second);
    if (pair.second == query && !fixed[pair.first]) query_side.push_back(pair.first);
  }
  // The loop: the query and its covisible keyframes where the recognised place puts them.
  const Sim3d current_from_old = loop.old_from_current_world.Inverse();
  for (int j : query_side)
    edges.push_back({matched, j, (before[j] * current_from_old) * before[matched].Inverse(), 1.0});

  const PoseGraphResult graph = OptimizePoseGraph(before, fixed, edges, options.pose_graph);
  if (!graph.usable) return out;
  out.pose_graph_initial_cost = graph.initial_cost;
  out.pose_graph_final_cost = graph.final_cost;
  const Eigen::Vector3d drifted_centre = keyframes[query].cam_from_world.Inverse().translation;
  out.drift_position = (loop.old_from_current_world * drifted_centre - drifted_centre).norm();
  out.drift_deg = AngleDeg(loop.old_from_current_world.rotation);
  out.drift_scale = loop.old_from_current_world.scale;

  // Points move with the oldest keyframe describing them; keyframes take their corrected pose.
  std::unordered_map<uint64_t, int> owner;
  for (int i = 0; i < n; ++i) {
    for (uint64_t id : keyframes[i].point_ids) owner.emplace(id, i);
  }
  std::vector<Sim3d> moved(n);  // new_from_old_world after the pose graph
  for (int i = 0; i < n; ++i) moved[i] = graph.cam_from_world[i].Inverse() * before[i];
  for (const auto& [id, i] : owner) {
    if (!fixed[i] && map->HasPoint(id)) map->MovePoint(id, moved[i] * map->Point(id));
  }
  std::vector<double> unit(n, 1.0);  // the pose graph's scale of each keyframe's camera frame
  for (int i = 0; i < n; ++i) {
    unit[i] = graph.cam_from_world[i].scale;
    if (!fixed[i]) map->FindKeyframe(keyframes[i].id)->cam_from_world = RigidCamFromWorld(graph.cam_from_world[i]);
  }
  for (const auto& [current_id, old_id] : loop.point_pairs) {
    if (!map->HasPoint(current_id) || !map->HasPoint(old_id)) continue;
    map->MergePoint(current_id, old_id);
    out.merged.emplace_back(current_id, old_id);
  }

  for (int i = 0; i < n; ++i) {
    const Keyframe& k = keyframes[i];
    out.keyframe_cam_from_world[k.id] = k.cam_from_world;
    // A point the keyframe saw at x_cam = T_before · p is at x_cam / unit in its camera frame
    // now: p_new = T_now⁻¹ · (x_cam / unit).
    out.new_from_old_world[k.id] = Sim3d(k.cam_from_world).Inverse() *
                                   Sim3d(1.0 / unit[i], Eigen::Quaterniond::Identity(), Eigen::Vector3d::Zero()) *
                                   before[i];
  }
  for (const auto& [id, x] : map->points_world()) {
    if (map->Describes(id)) out.points_world[id] = x;
  }
  out.usable = true;
  out.micros = clock.ElapsedMicros();
  return out;
}

}  // namespace marrt
