#include "server/core/map/map_delta.h"

#include <algorithm>
#include <cmath>

#include "server/core/util/field_error.h"

namespace marrt {

absl::Status MapDeltaOptions::Check() const {
  if (every_n_frames < 1) return InvalidField("every_n_frames", "must be at least 1");
  if (max_points < 1) return InvalidField("max_points", "must be at least 1");
  if (!(move_tolerance > 0.0 && move_tolerance < 1.0)) return InvalidField("move_tolerance", "must be in (0, 1)");
  return absl::OkStatus();
}

bool MapDeltaBuilder::Moved(const Eigen::Vector3d& before, const Eigen::Vector3d& now) const {
  const double tolerance = options_.move_tolerance * std::max(1.0, now.norm());
  return (now - before).squaredNorm() > tolerance * tolerance;
}

uint32_t MapDeltaBuilder::ColourAt(const Eigen::Vector3d& point_world, const CameraIntrinsics& camera,
                                   const std::optional<Rigid3d>& cam_from_world, const cv::Mat& bgr,
                                   const cv::Mat& gray) const {
  constexpr uint32_t kGrey = 0x808080;
  if (!cam_from_world) return kGrey;
  const Eigen::Vector3d x = *cam_from_world * point_world;
  if (!(x.z() > 1e-9)) return kGrey;
  const long u = std::lround(camera.fx * x.x() / x.z() + camera.cx);
  const long v = std::lround(camera.fy * x.y() / x.z() + camera.cy);
  const cv::Mat& image = bgr.empty() ? gray : bgr;
  if (image.empty() || u < 0 || v < 0 || u >= image.cols || v >= image.rows) return kGrey;
  if (image.type() == CV_8UC3) {
    const cv::Vec3b c = image.at<cv::Vec3b>(static_cast<int>(v), static_cast<int>(u));
    return (uint32_t{c[2]} << 16) | (uint32_t{c[1]} << 8) | c[0];
  }
  if (image.type() == CV_8UC1) {
    const uint32_t g = image.at<uint8_t>(static_cast<int>(v), static_cast<int>(u));
    return (g << 16) | (g << 8) | g;
  }
  return kGrey;
}

MapDelta MapDeltaBuilder::Update(const Map& map, const CameraIntrinsics& camera,
                                 const std::optional<Rigid3d>& cam_from_world, const cv::Mat& bgr,
                                 const cv::Mat& gray) {
  MapDelta delta;
  // Keyframes: few (the map keeps its newest), all compared.
  std::unordered_map<uint64_t, Rigid3d> keyframes_now;
  for (const Keyframe& k : map.keyframes()) {
    const Rigid3d world_from_cam = k.cam_from_world.Inverse();
    keyframes_now.emplace(k.id, world_from_cam);
    const auto sent = sent_keyframes_.find(k.id);
    if (sent == sent_keyframes_.end() || Moved(sent->second.translation, world_from_cam.translation) ||
        !sent->second.rotation.isApprox(world_from_cam.rotation, options_.move_tolerance)) {
      delta.keyframes.push_back({k.id, world_from_cam});
    }
  }
  for (auto it = sent_keyframes_.begin(); it != sent_keyframes_.end();) {
    if (keyframes_now.count(it->first) == 0) {
      delta.removed_keyframes.push_back(it->first);
      it = sent_keyframes_.erase(it);
    } else {
      ++it;
    }
  }
  for (const MapKeyframeUpdate& k : delta.keyframes) sent_keyframes_[k.id] = k.world_from_cam;

  // Points: removed ones first (never capped: they cost little), then changed ones up to the cap.
  for (auto it = sent_points_.begin(); it != sent_points_.end();) {
    if (!map.HasPoint(it->first)) {
      delta.removed_points.push_back(it->first);
      it = sent_points_.erase(it);
    } else {
      ++it;
    }
  }
  for (const auto& [id, position] : map.points_world()) {
    const int observations = map.Observations(id);
    const auto sent = sent_points_.find(id);
    const bool changed = sent == sent_points_.end() || sent->second.observations != observations ||
                         Moved(sent->second.position, position);
    if (!changed) continue;
    if (static_cast<int>(delta.points.size()) >= options_.max_points) {
      delta.truncated = true;
      continue;
    }
    const uint32_t rgb =
        sent == sent_points_.end() ? ColourAt(position, camera, cam_from_world, bgr, gray) : sent->second.rgb;
    delta.points.push_back({id, position, rgb, observations});
    sent_points_[id] = {position, rgb, observations};
  }
  // Sorted ids: the same map gives the same message, whatever the hash tables' order.
  std::sort(delta.points.begin(), delta.points.end(),
            [](const MapPointUpdate& a, const MapPointUpdate& b) { return a.id < b.id; });
  std::sort(delta.removed_points.begin(), delta.removed_points.end());
  std::sort(delta.keyframes.begin(), delta.keyframes.end(),
            [](const MapKeyframeUpdate& a, const MapKeyframeUpdate& b) { return a.id < b.id; });
  std::sort(delta.removed_keyframes.begin(), delta.removed_keyframes.end());
  delta.total_keyframes = static_cast<int>(sent_keyframes_.size());
  delta.total_points = static_cast<int>(sent_points_.size());
  return delta;
}

}  // namespace marrt
