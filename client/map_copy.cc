#include "client/map_copy.h"

#include <cstring>
#include <fstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace marrt::client {

void MapCopy::Apply(const v1::MapUpdate& update) {
  for (uint64_t id : update.removed_point_ids()) points_.erase(id);
  for (uint64_t id : update.removed_keyframe_ids()) keyframes_.erase(id);
  for (const v1::MapPoint& p : update.points()) points_[p.point_id()] = p;
  for (const v1::MapKeyframe& k : update.keyframes()) keyframes_[k.keyframe_id()] = k.world_from_cam();
  server_total_points_ = update.total_points();
}

absl::Status MapCopy::WritePly(const std::string& path) const {
  std::ofstream out(path, std::ios::binary);
  out << "ply\nformat binary_little_endian 1.0\ncomment marrt map points (outputs.map)\n"
      << "element vertex " << points_.size() << "\n"
      << "property float x\nproperty float y\nproperty float z\n"
      << "property uchar red\nproperty uchar green\nproperty uchar blue\n"
      << "property uint observations\nend_header\n";
  for (const auto& [id, p] : points_) {
    char record[3 * 4 + 3 + 4];
    const float xyz[3] = {static_cast<float>(p.position().x()), static_cast<float>(p.position().y()),
                          static_cast<float>(p.position().z())};
    std::memcpy(record, xyz, sizeof(xyz));  // x86 and arm64 are little-endian
    record[12] = static_cast<char>((p.rgb() >> 16) & 0xff);
    record[13] = static_cast<char>((p.rgb() >> 8) & 0xff);
    record[14] = static_cast<char>(p.rgb() & 0xff);
    const uint32_t observations = p.observations();
    std::memcpy(record + 15, &observations, sizeof(observations));
    out.write(record, sizeof(record));
  }
  if (!out) return absl::UnavailableError(absl::StrCat("cannot write ", path));
  return absl::OkStatus();
}

absl::Status MapCopy::WriteKeyframesTum(const std::string& path) const {
  std::ofstream out(path);
  out << "# keyframe_id tx ty tz qx qy qz qw (world_from_cam)\n";
  for (const auto& [id, t] : keyframes_) {
    out << absl::StrFormat("%d %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n", id, t.translation().x(), t.translation().y(),
                           t.translation().z(), t.rotation().x(), t.rotation().y(), t.rotation().z(), t.rotation().w());
  }
  if (!out) return absl::UnavailableError(absl::StrCat("cannot write ", path));
  return absl::OkStatus();
}

}  // namespace marrt::client
