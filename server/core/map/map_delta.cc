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
  return !((now - before).squaredNorm() <= tolerance * tolerance);  // NaN counts as moved
}

uint32_t MapDeltaBuilder::ColourAt(const Eigen::Vector3d& point_world, const CameraIntrinsics& camera,
                                   const std::optional<Rigid3d>& cam_from_world, const cv::Mat& bgr,
                                   const cv::Mat& gray) const {
  constexpr uint32_t kGrey = 0x808080;
  if (!cam_from_world) return kGrey;
  const Eigen::Vector3d x = *cam_from_world * point_world;
  if (!(x.z() > 1e-9)) return kGrey;
  const double uf = camera.fx * x.x() / x.z() + camera.cx, vf = camera.fy * x.y() / x.z() + camera.cy;
  const cv::Mat& image = bgr.empty() ? gray : bgr;
  // Checked before rounding: NaN and values beyond long's range never reach lround.
  if (image.empty() || !(uf > -0.5 && vf > -0.5 && uf < image.cols - 0.5 && vf < image.rows - 0.5)) return kGrey;
  const long u = std::lround(uf), v = std::lround(vf);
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
        !(sent->second.rotation.angularDistance(world_from_cam.rotation) <= options_.move_tolerance)) {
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
  // Changed points, never-sent ones first, then those sent longest ago, up to the cap.
  ++updates_;
  struct Candidate {
    uint64_t last_update;  // 0: never sent
    uint64_t id;
  };
  std::vector<Candidate> changed;
  for (const auto& [id, position] : map.points_world()) {
    const auto sent = sent_points_.find(id);
    if (sent == sent_points_.end()) {
      changed.push_back({0, id});
    } else if (sent->second.observations != map.Observations(id) || Moved(sent->second.position, position)) {
      changed.push_back({sent->second.update, id});
    }
  }
  const size_t cap = static_cast<size_t>(options_.max_points);
  delta.truncated = changed.size() > cap;
  if (delta.truncated) {
    std::nth_element(changed.begin(), changed.begin() + static_cast<std::ptrdiff_t>(cap), changed.end(),
                     [](const Candidate& a, const Candidate& b) {
                       return a.last_update != b.last_update ? a.last_update < b.last_update : a.id < b.id;
                     });
    changed.resize(cap);
  }
  truncated_ = delta.truncated;
  for (const Candidate& c : changed) {
    const Eigen::Vector3d& position = map.Point(c.id);
    const auto sent = sent_points_.find(c.id);
    const uint32_t rgb =
        sent == sent_points_.end() ? ColourAt(position, camera, cam_from_world, bgr, gray) : sent->second.rgb;
    const int observations = map.Observations(c.id);
    delta.points.push_back({c.id, position, rgb, observations});
    sent_points_[c.id] = {position, rgb, observations, updates_};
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
