// The client's copy of a session's map (outputs.map, issue 16): every MapUpdate delta applied in
// order (removals, then additions and moves), written at the end of a run as `map.ply` — the map
// points with their colour and observation count, readable by MeshLab, CloudCompare or Open3D —
// and `map_keyframes.tum` (each keyframe's world_from_cam, the keyframe id in the time column).
#pragma once

#include <cstdint>
#include <map>
#include <string>

#include "absl/status/status.h"
#include "marrt/v1/marrt.pb.h"

namespace marrt::client {

class MapCopy {
 public:
  void Apply(const v1::MapUpdate& update);

  size_t num_points() const { return points_.size(); }
  size_t num_keyframes() const { return keyframes_.size(); }
  // What the server said the copy holds after the last update (a check on the deltas).
  uint32_t server_total_points() const { return server_total_points_; }

  // Binary little-endian PLY: x y z (float), red green blue (uchar), observations (uint).
  absl::Status WritePly(const std::string& path) const;
  absl::Status WriteKeyframesTum(const std::string& path) const;

 private:
  std::map<uint64_t, v1::MapPoint> points_;
  std::map<uint64_t, v1::Transform> keyframes_;
  uint32_t server_total_points_ = 0;
};

}  // namespace marrt::client
