#include "server/core/map/map.h"

#include <algorithm>
#include <utility>

namespace marrt {

uint64_t Map::AddPoint(const Eigen::Vector3d& point_world) {
  const uint64_t id = next_point_id_++;
  points_world_[id] = point_world;
  return id;
}

void Map::MovePoint(uint64_t id, const Eigen::Vector3d& point_world) {
  const auto it = points_world_.find(id);
  if (it != points_world_.end()) it->second = point_world;
}

void Map::ReleasePoint(uint64_t id) {
  if (Describes(id)) return;
  points_world_.erase(id);
  rejections_.erase(id);
}

void Map::CountRejection(uint64_t id) {
  if (Describes(id)) ++rejections_[id];
}

void Map::RemovePoints(const std::vector<uint64_t>& ids) {
  const std::unordered_set<uint64_t> forget(ids.begin(), ids.end());
  for (Keyframe& k : keyframes_) {
    if (std::none_of(k.point_ids.begin(), k.point_ids.end(), [&](uint64_t id) { return forget.count(id) > 0; }))
      continue;
    size_t kept = 0;
    cv::Mat descriptors;
    for (size_t i = 0; i < k.point_ids.size(); ++i) {
      if (forget.count(k.point_ids[i])) continue;
      k.point_ids[kept] = k.point_ids[i];
      k.pixels[kept] = k.pixels[i];
      k.xy[kept] = k.xy[i];
      descriptors.push_back(k.descriptors.row(static_cast<int>(i)));
      ++kept;
    }
    k.point_ids.resize(kept);
    k.pixels.resize(kept);
    k.xy.resize(kept);
    k.descriptors = kept > 0 ? descriptors : cv::Mat(0, k.descriptors.cols, k.descriptors.type());
  }
  for (uint64_t id : forget) references_.erase(id);
  for (uint64_t id : ids) {
    points_world_.erase(id);
    rejections_.erase(id);
  }
}

uint64_t Map::AddKeyframe(Keyframe keyframe, const std::unordered_set<uint64_t>& tracked) {
  keyframe.id = next_keyframe_id_++;
  const uint64_t id = keyframe.id;
  for (uint64_t p : keyframe.point_ids) ++references_[p];
  keyframes_.push_back(std::move(keyframe));
  while (static_cast<int>(keyframes_.size()) > max_keyframes_) {
    for (uint64_t p : keyframes_.front().point_ids) {
      auto it = references_.find(p);
      if (it == references_.end() || --it->second > 0) continue;
      references_.erase(it);
      // Described by the dropped keyframe alone: it goes unless a track still follows it.
      if (!tracked.count(p)) {
        points_world_.erase(p);
        rejections_.erase(p);
      }
    }
    keyframes_.pop_front();
  }
  return id;
}

void Map::MergePoint(uint64_t from, uint64_t into) {
  if (from == into || !HasPoint(from) || !HasPoint(into)) return;
  int moved = 0;
  for (Keyframe& k : keyframes_) {
    for (uint64_t& id : k.point_ids) {
      if (id == from) id = into, ++moved;
    }
  }
  if (moved > 0) references_[into] += moved;
  references_.erase(from);
  points_world_.erase(from);
  rejections_.erase(from);
}

std::vector<uint64_t> Map::Covisible(uint64_t id, int min_shared) const {
  std::unordered_set<uint64_t> points;
  for (const Keyframe& k : keyframes_) {
    if (k.id == id) points.insert(k.point_ids.begin(), k.point_ids.end());
  }
  std::vector<uint64_t> covisible;
  for (const Keyframe& k : keyframes_) {
    if (k.id == id) continue;
    int shared = 0;
    for (uint64_t p : k.point_ids) shared += static_cast<int>(points.count(p));
    if (shared >= min_shared) covisible.push_back(k.id);
  }
  return covisible;
}

Keyframe* Map::FindKeyframe(uint64_t id) {
  return const_cast<Keyframe*>(static_cast<const Map*>(this)->FindKeyframe(id));
}

const Keyframe* Map::FindKeyframe(uint64_t id) const {
  for (const Keyframe& k : keyframes_) {
    if (k.id == id) return &k;
  }
  return nullptr;
}

void Map::Rescale(double s) {
  for (auto& [id, x] : points_world_) x *= s;
  for (Keyframe& k : keyframes_) k.cam_from_world.translation *= s;
  scale_is_metric_ = true;
}

void Map::Transform(const Rigid3d& new_from_old) {
  for (auto& [id, x] : points_world_) x = new_from_old * x;
  const Rigid3d old_from_new = new_from_old.Inverse();
  for (Keyframe& k : keyframes_) k.cam_from_world = k.cam_from_world * old_from_new;
}

Map Map::Described() const {
  Map map(max_keyframes_);
  map.next_point_id_ = next_point_id_;
  map.next_keyframe_id_ = next_keyframe_id_;
  for (const auto& [id, x] : points_world_) {
    if (Describes(id)) map.points_world_.emplace(id, x);
  }
  map.keyframes_ = keyframes_;
  map.references_ = references_;
  map.keyframes_made_ = keyframes_made_;
  map.scale_is_metric_ = scale_is_metric_;
  map.archive_id = archive_id;
  return map;
}

void Map::Adopt(Map other) {
  uint64_t next_point_id = next_point_id_;
  for (const auto& [id, x] : other.points_world_) next_point_id = std::max(next_point_id, id + 1);
  *this = std::move(other);
  next_point_id_ = next_point_id;
  archive_id = 0;
}

void Map::Clear() {
  points_world_.clear();
  rejections_.clear();
  keyframes_.clear();
  references_.clear();
  keyframes_made_ = 0;
  scale_is_metric_ = false;
  archive_id = 0;
}

}  // namespace marrt
