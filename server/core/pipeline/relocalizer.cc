#include "server/core/pipeline/relocalizer.h"

#include "absl/strings/str_cat.h"
#include "server/core/track/orb_describer.h"
#include "server/core/util/field_error.h"

namespace marrt {

absl::Status RelocalizerOptions::Check() const {
  if (keyframes_tried < 1) return InvalidField("relocalizer.keyframes_tried", "must be at least 1");
  if (min_matches < 4) return InvalidField("relocalizer.min_matches", "must be at least 4");
  if (min_inliers < 4 || min_inliers > min_matches) {
    return InvalidField("relocalizer.min_inliers", "must lie in [4, min_matches]");
  }
  if (!(min_inlier_ratio >= 0.0 && min_inlier_ratio <= 1.0)) {
    return InvalidField("relocalizer.min_inlier_ratio", "must lie in [0, 1]");
  }
  return absl::OkStatus();
}

OrbFeatures DescribeFrame(const cv::Mat& gray, const FeatureExtractor& extractor) {
  // The same detector as the keyframes', so that the same scene points come out at the same
  // places and their descriptors match.
  return DescribePoints(gray, extractor.Detect(gray, {}), nullptr);
}

Relocalization Relocalize(const cv::Mat& gray, const KeyframeMap& map,
                          const std::unordered_map<uint64_t, Eigen::Vector3d>& points_world,
                          const FeatureExtractor& extractor, const PointRectifier& rectifier, const PnpEstimator& pnp,
                          const RelocalizerOptions& options) {
  if (map.empty()) return Relocalize(OrbFeatures(), map, points_world, rectifier, pnp, options);
  return Relocalize(DescribeFrame(gray, extractor), map, points_world, rectifier, pnp, options);
}

Relocalization Relocalize(const OrbFeatures& frame, const KeyframeMap& map,
                          const std::unordered_map<uint64_t, Eigen::Vector3d>& points_world,
                          const PointRectifier& rectifier, const PnpEstimator& pnp, const RelocalizerOptions& options) {
  Relocalization best;
  best.reason = "no keyframes";
  if (map.empty()) return best;
  if (frame.descriptors.empty()) {
    best.reason = "relocalisation: no corners in the frame";
    return best;
  }
  // 2-D–3-D correspondences for one PnP: one keyframe's matches, or the pool of all tried.
  struct Candidate {
    uint64_t keyframe_id = 0;
    std::vector<Eigen::Vector3d> points;
    std::vector<cv::Point2f> pixels;
    std::vector<uint64_t> ids;
  };
  std::vector<Candidate> candidates;
  // Pooled: per frame corner its best match over the keyframes, then per map point its best corner.
  struct Pooled {
    int distance;
    uint64_t point_id;
    uint64_t keyframe_id;
  };
  std::unordered_map<int, Pooled> by_corner;
  int tried = 0;
  for (auto it = map.keyframes().rbegin(); it != map.keyframes().rend() && tried < options.keyframes_tried; ++it, ++tried) {
    const Keyframe& keyframe = *it;
    Candidate c;
    c.keyframe_id = keyframe.id;
    for (const DescriptorMatch& m : MatchDescriptors(frame.descriptors, keyframe.descriptors)) {
      const auto p = points_world.find(keyframe.point_ids[m.train]);
      if (p == points_world.end()) continue;
      if (options.pool_keyframes) {
        const auto [pooled, fresh] = by_corner.try_emplace(m.query, Pooled{m.distance, p->first, keyframe.id});
        if (!fresh && m.distance < pooled->second.distance) pooled->second = {m.distance, p->first, keyframe.id};
        continue;
      }
      c.points.push_back(p->second);
      c.pixels.push_back(frame.points[m.query]);
      c.ids.push_back(p->first);
    }
    if (!options.pool_keyframes) candidates.push_back(std::move(c));
  }
  if (options.pool_keyframes) {
    std::unordered_map<uint64_t, std::pair<int, int>> by_point;  // point -> (distance, corner)
    std::unordered_map<uint64_t, int> votes;                     // keyframe -> pooled matches
    for (const auto& [corner, m] : by_corner) {
      const auto [it, fresh] = by_point.try_emplace(m.point_id, m.distance, corner);
      if (!fresh && m.distance < it->second.first) it->second = {m.distance, corner};
    }
    Candidate c;
    int most_votes = 0;
    for (const auto& [point_id, match] : by_point) {
      c.points.push_back(points_world.at(point_id));
      c.pixels.push_back(frame.points[match.second]);
      c.ids.push_back(point_id);
      const int v = ++votes[by_corner.at(match.second).keyframe_id];
      if (v > most_votes) {
        most_votes = v;
        c.keyframe_id = by_corner.at(match.second).keyframe_id;
      }
    }
    candidates.push_back(std::move(c));
  }
  int best_inliers = 0, most_matches = 0, best_matches = 0;
  for (const Candidate& c : candidates) {
    most_matches = std::max(most_matches, static_cast<int>(c.points.size()));
    if (static_cast<int>(c.points.size()) < options.min_matches) continue;
    std::vector<Eigen::Vector2d> xy;
    rectifier.ToNormalized(c.pixels, &xy);
    const PnpResult result = pnp.Estimate(c.points, xy, rectifier.intrinsics());
    if (!result.success || static_cast<int>(result.inliers.size()) <= best_inliers) continue;
    best_inliers = static_cast<int>(result.inliers.size());
    best_matches = static_cast<int>(c.points.size());
    best.cam_from_world = result.cam_from_world;
    best.keyframe_id = c.keyframe_id;
    best.pixels.clear();
    best.point_ids.clear();
    for (int k : result.inliers) {
      best.pixels.push_back(c.pixels[k]);
      best.point_ids.push_back(c.ids[k]);
    }
  }
  best.matches = best_matches;
  const double ratio = best_matches > 0 ? static_cast<double>(best_inliers) / best_matches : 0.0;
  best.success = best_inliers >= options.min_inliers && ratio >= options.min_inlier_ratio;
  if (!best.success) {
    best.reason = absl::StrCat("relocalisation: at most ", most_matches, " descriptor matches and ", best_inliers,
                               " PnP inliers (of ", best_matches, " matches) against the newest ", tried,
                               options.pool_keyframes ? " keyframes pooled; " : " keyframes; ", options.min_inliers,
                               " inliers and an inlier ratio of ", options.min_inlier_ratio, " needed");
  }
  return best;
}

}  // namespace marrt
