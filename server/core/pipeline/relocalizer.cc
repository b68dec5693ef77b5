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
  return absl::OkStatus();
}

Relocalization Relocalize(const cv::Mat& gray, const KeyframeMap& map,
                          const std::unordered_map<uint64_t, Eigen::Vector3d>& points_world,
                          const FeatureExtractor& extractor, const PointRectifier& rectifier, const PnpEstimator& pnp,
                          const RelocalizerOptions& options) {
  Relocalization best;
  best.reason = "no keyframes";
  if (map.empty()) return best;
  // The frame's corners found as the keyframes' were (the same detector), so that the same
  // scene points come out at the same places and their descriptors match.
  const OrbFeatures frame = DescribePoints(gray, extractor.Detect(gray, {}), nullptr);
  if (frame.descriptors.empty()) {
    best.reason = "relocalisation: no corners in the frame";
    return best;
  }
  int best_inliers = 0, most_matches = 0;
  int tried = 0;
  for (auto it = map.keyframes().rbegin(); it != map.keyframes().rend() && tried < options.keyframes_tried; ++it, ++tried) {
    const Keyframe& keyframe = *it;
    const std::vector<DescriptorMatch> matches = MatchDescriptors(frame.descriptors, keyframe.descriptors);
    std::vector<Eigen::Vector3d> points;
    std::vector<cv::Point2f> pixels;
    std::vector<uint64_t> ids;
    for (const DescriptorMatch& m : matches) {
      const auto p = points_world.find(keyframe.point_ids[m.train]);
      if (p == points_world.end()) continue;
      points.push_back(p->second);
      pixels.push_back(frame.points[m.query]);
      ids.push_back(p->first);
    }
    most_matches = std::max(most_matches, static_cast<int>(points.size()));
    if (static_cast<int>(points.size()) < options.min_matches) continue;
    std::vector<Eigen::Vector2d> xy;
    rectifier.ToNormalized(pixels, &xy);
    const PnpResult result = pnp.Estimate(points, xy, rectifier.intrinsics());
    if (!result.success || static_cast<int>(result.inliers.size()) <= best_inliers) continue;
    best_inliers = static_cast<int>(result.inliers.size());
    best.cam_from_world = result.cam_from_world;
    best.keyframe_id = keyframe.id;
    best.pixels.clear();
    best.point_ids.clear();
    for (int k : result.inliers) {
      best.pixels.push_back(pixels[k]);
      best.point_ids.push_back(ids[k]);
    }
  }
  best.success = best_inliers >= options.min_inliers;
  best.reason = best.success ? std::string()
                             : absl::StrCat("relocalisation: at most ", most_matches, " descriptor matches and ",
                                            best_inliers, " PnP inliers against the newest ", tried, " keyframes, ",
                                            options.min_inliers, " inliers needed");
  return best;
}

}  // namespace marrt
