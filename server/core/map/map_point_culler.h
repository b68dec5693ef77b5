// Culling of bad map points (thesis 4.4.7, "Map": the map keeps only points its keyframes agree
// on). KLT tracks drop a point as soon as PnP rejects its track, but a point a keyframe
// describes outlives its track (relocalisation, bundle adjustment and joining cameras use it),
// so a mistriangulated or mismatched one would stay for good. At every keyframe a point goes when
//   - it lies behind, or reprojects more than `max_reprojection_px` from its observation in, a
//     keyframe that describes it (checked against every keyframe's current pose, so points a
//     bundle adjustment or a rescale left inconsistent go too), or
//   - PnP rejected its tracks `max_rejections` times (each rejection is of a new track:
//     relocalisation re-finds described points).
// Complexity: O(K·P) for K keyframes of P points each.
#pragma once

#include <cstdint>
#include <vector>

#include "absl/status/status.h"
#include "server/core/map/map.h"

namespace marrt {

struct MapPointCullerOptions {
  bool enabled = true;
  double max_reprojection_px = 4.0;
  int max_rejections = 2;
  absl::Status Check() const;
};

struct CullDecision {
  std::vector<uint64_t> points;                    // to remove, ascending
  int behind = 0, reprojection = 0, rejected = 0;  // why (a point counts once, first reason)
};

// The points of `map` that fail the checks above (its rejection counts are the PnP
// rejections); `focal_px` converts the normalised reprojection error.
CullDecision FindBadPoints(const Map& map, double focal_px, const MapPointCullerOptions& options);

// FindBadPoints, and the points found leave the map (Map::RemovePoints).
CullDecision CullBadPoints(double focal_px, const MapPointCullerOptions& options, Map* map);

}  // namespace marrt
