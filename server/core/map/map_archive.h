// The maps a session left at shot boundaries (thesis 4.2.9 ShoBouD, 4.4.7 "Map"; issue 5): a cut
// starts a new map in a new world frame, but the old one is archived — its keyframes with their
// ORB descriptors, the map points they describe, its world frame (implicit in their
// coordinates) and whether its unit is the metre. When the first scene returns, a frame
// relocalises into its map (relocalizer.h, against keyframes of each archived map) and
// the session carries on in that map's world frame; the map it leaves is archived in turn.
// Random descriptor matches against another scene are refused by a minimum of PnP inliers and
// a minimum inlier ratio (options below). At most `max_maps` are kept, the oldest dropped.
// Complexity: Relocalize O(M·K·n·m) for M maps, K keyframes tried each, n frame descriptors
// against m per keyframe, plus one PnP per keyframe with matches enough.
#pragma once

#include <cstdint>
#include <deque>

#include "absl/status/status.h"
#include "server/core/camera/point_rectifier.h"
#include "server/core/map/map.h"
#include "server/core/map/relocalizer.h"
#include "server/core/track/orb_describer.h"
#include "server/core/understand/pnp_estimator.h"

namespace marrt {

struct MapArchiveOptions {
  // Archived maps kept (the newest); 0 turns archiving, and relocalising after a cut, off.
  int max_maps = 3;
  // While maps are archived, a frame is tried against them on every shot boundary, on every
  // frame without a map pose (the new map initialising, or lost), and on every
  // `every_frames`-th frame while the current map tracks (the try costs ~8 ms at 640x480).
  int every_frames = 5;
  // Stricter than after a loss: the frame may show another scene entirely, whose random
  // matches must never switch the session into the wrong map.
  RelocalizerOptions relocalizer = [] {
    RelocalizerOptions o;
    o.min_matches = 30;
    o.min_inliers = 30;
    o.min_inlier_ratio = 0.5;
    o.pool_keyframes = true;
    return o;
  }();
  absl::Status Check() const;
};

struct ArchiveRelocalization {
  int index = -1;                 // into MapArchive::maps(); -1: none
  Relocalization relocalization;  // its reason says why when none
};

class MapArchive {
 public:
  explicit MapArchive(const MapArchiveOptions& options) : options_(options) {}

  // Archives `map` (Map::Described(); one without keyframes is not kept: nothing could
  // relocalise into it) and sets its archive_id; the oldest beyond max_maps is dropped.
  void Add(Map map);
  // Removes and returns maps()[index].
  Map Take(int index);
  const std::deque<Map>& maps() const { return maps_; }
  bool empty() const { return maps_.empty(); }
  void Clear() { maps_.clear(); }

  // The archived map `frame` relocalises into with the most PnP inliers, if any passes the
  // options' checks.
  ArchiveRelocalization Relocalize(const OrbFeatures& frame, const PointRectifier& rectifier,
                                   const PnpEstimator& pnp) const;

 private:
  MapArchiveOptions options_;
  uint64_t next_id_ = 1;
  std::deque<Map> maps_;
};

}  // namespace marrt
