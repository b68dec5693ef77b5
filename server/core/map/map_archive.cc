#include "server/core/map/map_archive.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "server/core/util/field_error.h"

namespace marrt {

absl::Status MapArchiveOptions::Check() const {
  if (max_maps < 0 || max_maps > 64) return InvalidField("map_archive.max_maps", "must lie in [0, 64]");
  if (every_frames < 1) return InvalidField("map_archive.every_frames", "must be at least 1");
  return PrefixField(relocalizer.Check(), "map_archive");
}

void MapArchive::Add(Map map) {
  if (options_.max_maps == 0 || map.empty()) return;
  map.archive_id = next_id_++;
  maps_.push_back(std::move(map));
  while (static_cast<int>(maps_.size()) > options_.max_maps) maps_.pop_front();
}

Map MapArchive::Take(int index) {
  Map map = std::move(maps_.at(index));
  maps_.erase(maps_.begin() + index);
  return map;
}

ArchiveRelocalization MapArchive::Relocalize(const OrbFeatures& frame, const PointRectifier& rectifier,
                                             const PnpEstimator& pnp) const {
  ArchiveRelocalization best;
  best.relocalization.reason = "no archived maps";
  for (int i = static_cast<int>(maps_.size()) - 1; i >= 0; --i) {  // the newest first
    Relocalization r = marrt::Relocalize(frame, maps_[i], rectifier, pnp, options_.relocalizer);
    const bool better = r.success && (best.index < 0 || r.pixels.size() > best.relocalization.pixels.size());
    if (better) {
      best.index = i;
      best.relocalization = std::move(r);
    } else if (best.index < 0) {
      best.relocalization.reason = absl::StrCat("archived map ", maps_[i].archive_id, ": ", r.reason);
    }
  }
  return best;
}

}  // namespace marrt
