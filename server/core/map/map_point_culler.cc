#include "server/core/map/map_point_culler.h"

#include <algorithm>
#include <unordered_set>

#include "server/core/util/field_error.h"

namespace marrt {

absl::Status MapPointCullerOptions::Check() const {
  if (!(max_reprojection_px > 0.0)) return InvalidField("culling.max_reprojection_px", "must be positive");
  if (max_rejections < 1) return InvalidField("culling.max_rejections", "must be at least 1");
  return absl::OkStatus();
}

CullDecision FindBadPoints(const Map& map, double focal_px, const MapPointCullerOptions& options) {
  const Map::PointTable& points_world = map.points_world();
  CullDecision decision;
  if (!options.enabled) return decision;
  const double max_sq = (options.max_reprojection_px / focal_px) * (options.max_reprojection_px / focal_px);
  std::unordered_set<uint64_t> bad;  // each counted once, under its first reason
  auto mark = [&](uint64_t id, int* reason) {
    if (bad.insert(id).second) ++*reason;
  };
  for (const auto& [id, count] : map.rejections()) {
    if (count >= options.max_rejections && points_world.count(id) && map.Describes(id)) mark(id, &decision.rejected);
  }
  for (const Keyframe& keyframe : map.keyframes()) {
    for (size_t i = 0; i < keyframe.point_ids.size(); ++i) {
      const uint64_t id = keyframe.point_ids[i];
      if (bad.count(id)) continue;
      const auto point = points_world.find(id);
      if (point == points_world.end()) continue;
      const Eigen::Vector3d x = keyframe.cam_from_world * point->second;
      if (!(x.z() > 0.0)) {
        mark(id, &decision.behind);
      } else if ((x.head<2>() / x.z() - keyframe.xy[i]).squaredNorm() > max_sq) {
        mark(id, &decision.reprojection);
      }
    }
  }
  decision.points.assign(bad.begin(), bad.end());
  std::sort(decision.points.begin(), decision.points.end());
  return decision;
}

CullDecision CullBadPoints(double focal_px, const MapPointCullerOptions& options, Map* map) {
  CullDecision bad = FindBadPoints(*map, focal_px, options);
  if (!bad.points.empty()) map->RemovePoints(bad.points);
  return bad;
}

}  // namespace marrt
