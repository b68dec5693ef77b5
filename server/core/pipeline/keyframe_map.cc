#include "server/core/pipeline/keyframe_map.h"

#include <algorithm>
#include <unordered_set>

namespace marrt {

std::vector<uint64_t> KeyframeMap::Add(Keyframe keyframe) {
  keyframe.id = next_id_++;
  for (uint64_t p : keyframe.point_ids) ++references_[p];
  keyframes_.push_back(std::move(keyframe));
  std::vector<uint64_t> released;
  while (static_cast<int>(keyframes_.size()) > max_keyframes_) {
    for (uint64_t p : keyframes_.front().point_ids) {
      auto it = references_.find(p);
      if (it != references_.end() && --it->second == 0) {
        references_.erase(it);
        released.push_back(p);
      }
    }
    keyframes_.pop_front();
  }
  return released;
}

std::vector<uint64_t> KeyframeMap::Covisible(uint64_t id, int min_shared) const {
  std::unordered_set<uint64_t> points;
  for (const Keyframe& k : keyframes_) {
    if (k.id == id) points.insert(k.point_ids.begin(), k.point_ids.end());
  }
  std::vector<uint64_t> covisible;
  for (const Keyframe& k : keyframes_) {
    if (k.id == id) continue;
    int shared = 0;
    for (uint64_t p : k.point_ids) shared += points.count(p);
    if (shared >= min_shared) covisible.push_back(k.id);
  }
  return covisible;
}

Keyframe* KeyframeMap::Find(uint64_t id) {
  for (Keyframe& k : keyframes_) {
    if (k.id == id) return &k;
  }
  return nullptr;
}

void KeyframeMap::Forget(const std::vector<uint64_t>& point_ids) {
  const std::unordered_set<uint64_t> forget(point_ids.begin(), point_ids.end());
  for (Keyframe& k : keyframes_) {
    if (std::none_of(k.point_ids.begin(), k.point_ids.end(), [&](uint64_t id) { return forget.count(id) > 0; })) continue;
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
}

void KeyframeMap::Rescale(double s) {
  for (Keyframe& k : keyframes_) k.cam_from_world.translation *= s;
}

void KeyframeMap::Clear() {
  keyframes_.clear();
  references_.clear();
}

}  // namespace marrt
