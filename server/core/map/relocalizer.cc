#include "server/core/map/relocalizer.h"

#include <cmath>
#include <unordered_map>

#include <opencv2/core/hal/hal.hpp>

#include "absl/strings/str_cat.h"
#include "server/core/track/orb_describer.h"
#include "server/core/util/field_error.h"

namespace marrt {

namespace {

// Guided matching (ORB-SLAM's search by projection): every map point the keyframes describe is
// projected with `cam_from_world`, and the frame corner within `radius_px` of it whose
// descriptor is nearest to one of the point's (each keyframe that describes it gives one) is
// its match, if within `max_distance` bits; a corner goes to the point it is nearest to.
// Correct matches the descriptor-only search missed (another corner nearer in descriptor
// space, or only an older keyframe's view close enough) come back this way, and a wrong pose
// finds hardly any. O(P·c) for P points and c corners near each projection.
// 2-D–3-D correspondences for one PnP.
struct Correspondences {
  std::vector<Eigen::Vector3d> points;
  std::vector<cv::Point2f> pixels;
  std::vector<uint64_t> ids;
};

// The pose and the inliers of `result`, a PnP on `c`, become `found`'s.
void TakePose(const PnpResult& result, const Correspondences& c, Relocalization* found) {
  found->cam_from_world = result.cam_from_world;
  found->pixels.clear();
  found->point_ids.clear();
  for (int k : result.inliers) {
    found->pixels.push_back(c.pixels[k]);
    found->point_ids.push_back(c.ids[k]);
  }
}

Correspondences SearchByProjection(const OrbFeatures& frame, const std::vector<Eigen::Vector2d>& frame_xy,
                                   const Map& map, const Rigid3d& cam_from_world, double focal_px, double radius_px,
                                   int max_distance) {
  const Map::PointTable& points_world = map.points_world();
  // The frame's corners on a grid of cells one search radius wide, in normalised coordinates.
  const double cell = radius_px / focal_px;
  std::unordered_map<uint64_t, std::vector<int>> grid;
  auto key = [](int64_t cx, int64_t cy) {
    return (static_cast<uint64_t>(cx) << 32) ^ static_cast<uint32_t>(static_cast<int32_t>(cy));
  };
  for (size_t i = 0; i < frame_xy.size(); ++i) {
    grid[key(static_cast<int64_t>(std::floor(frame_xy[i].x() / cell)),
             static_cast<int64_t>(std::floor(frame_xy[i].y() / cell)))]
        .push_back(static_cast<int>(i));
  }
  // Every point's descriptors, one row per keyframe that describes it.
  std::unordered_map<uint64_t, std::vector<const uchar*>> descriptors;
  for (const Keyframe& keyframe : map.keyframes()) {
    for (size_t r = 0; r < keyframe.point_ids.size(); ++r) {
      if (points_world.count(keyframe.point_ids[r])) {
        descriptors[keyframe.point_ids[r]].push_back(keyframe.descriptors.ptr<uchar>(static_cast<int>(r)));
      }
    }
  }
  const double radius_sq = cell * cell;
  std::unordered_map<int, std::pair<int, uint64_t>> by_corner;  // corner -> (distance, point)
  for (const auto& [id, rows] : descriptors) {
    const Eigen::Vector3d x = cam_from_world * points_world.at(id);
    if (x.z() <= 0.0) continue;
    const Eigen::Vector2d xy = x.head<2>() / x.z();
    if (!(xy.cwiseAbs().maxCoeff() < 10.0)) continue;  // far outside any lens's view
    const int64_t cx = static_cast<int64_t>(std::floor(xy.x() / cell)),
                  cy = static_cast<int64_t>(std::floor(xy.y() / cell));
    int best = max_distance + 1, best_corner = -1;
    for (int64_t gy = cy - 1; gy <= cy + 1; ++gy) {
      for (int64_t gx = cx - 1; gx <= cx + 1; ++gx) {
        const auto it = grid.find(key(gx, gy));
        if (it == grid.end()) continue;
        for (int c : it->second) {
          if ((frame_xy[c] - xy).squaredNorm() > radius_sq) continue;
          for (const uchar* row : rows) {
            const int d = cv::hal::normHamming(frame.descriptors.ptr<uchar>(c), row, frame.descriptors.cols);
            if (d < best) {
              best = d;
              best_corner = c;
            }
          }
        }
      }
    }
    if (best_corner < 0) continue;
    const auto [it, fresh] = by_corner.try_emplace(best_corner, best, id);
    if (!fresh && best < it->second.first) it->second = {best, id};
  }
  Correspondences out;
  for (const auto& [corner, match] : by_corner) {
    out.points.push_back(points_world.at(match.second));
    out.pixels.push_back(frame.points[corner]);
    out.ids.push_back(match.second);
  }
  return out;
}

}  // namespace

std::vector<int> KeyframesTried(int keyframes, int tried) {
  std::vector<int> indices;
  if (keyframes <= tried) {
    for (int k = keyframes - 1; k >= 0; --k) indices.push_back(k);
    return indices;
  }
  // The newest half (rounded up), then the rest spread evenly over the older keyframes, the
  // oldest included: a view the map saw long ago has a keyframe near it among them.
  const int newest = (tried + 1) / 2, spread = tried - newest, older = keyframes - newest;
  for (int k = keyframes - 1; k >= older; --k) indices.push_back(k);
  for (int i = 0; i < spread; ++i) {
    // Evenly over [0, older - 1], from the newest of them back to the oldest.
    const int k = spread == 1 ? 0 : static_cast<int>(std::lround((older - 1) * (spread - 1 - i) / double(spread - 1)));
    if (indices.back() != k) indices.push_back(k);
  }
  return indices;
}

absl::Status RelocalizerOptions::Check() const {
  if (keyframes_tried < 1) return InvalidField("relocalizer.keyframes_tried", "must be at least 1");
  if (min_matches < 4) return InvalidField("relocalizer.min_matches", "must be at least 4");
  if (min_inliers < 4 || min_inliers > min_matches) {
    return InvalidField("relocalizer.min_inliers", "must lie in [4, min_matches]");
  }
  if (!(min_inlier_ratio >= 0.0 && min_inlier_ratio <= 1.0)) {
    return InvalidField("relocalizer.min_inlier_ratio", "must lie in [0, 1]");
  }
  if (guided_radius_px < 0.0) return InvalidField("relocalizer.guided_radius_px", "must be non-negative");
  if (guided_max_distance < 0 || guided_max_distance > 256) {
    return InvalidField("relocalizer.guided_max_distance", "must lie in [0, 256]");
  }
  if (guided_min_inliers < 4) return InvalidField("relocalizer.guided_min_inliers", "must be at least 4");
  return absl::OkStatus();
}

OrbFeatures DescribeFrame(const cv::Mat& gray, const FeatureExtractor& extractor) {
  // The same detector as the keyframes', so that the same scene points come out at the same
  // places and their descriptors match.
  return DescribePoints(gray, extractor.Detect(gray, {}), nullptr);
}

Relocalization Relocalize(const cv::Mat& gray, const Map& map, const FeatureExtractor& extractor,
                          const PointRectifier& rectifier, const PnpEstimator& pnp, const RelocalizerOptions& options) {
  if (map.empty()) return Relocalize(OrbFeatures(), map, rectifier, pnp, options);
  return Relocalize(DescribeFrame(gray, extractor), map, rectifier, pnp, options);
}

Relocalization Relocalize(const OrbFeatures& frame, const Map& map, const PointRectifier& rectifier,
                          const PnpEstimator& pnp, const RelocalizerOptions& options) {
  const Map::PointTable& points_world = map.points_world();
  Relocalization best;
  best.reason = "no keyframes";
  if (map.empty()) return best;
  if (frame.descriptors.empty()) {
    best.reason = "relocalisation: no corners in the frame";
    return best;
  }
  // One PnP's correspondences: one keyframe's matches, or the pool of all tried.
  struct Candidate : Correspondences {
    uint64_t keyframe_id = 0;
  };
  std::vector<Candidate> candidates;
  // Pooled: per frame corner its best match over the keyframes, then per map point its best corner.
  struct Pooled {
    int distance;
    uint64_t point_id;
    uint64_t keyframe_id;
  };
  std::unordered_map<int, Pooled> by_corner;
  const std::vector<int> tried_keyframes =
      KeyframesTried(static_cast<int>(map.keyframes().size()), options.keyframes_tried);
  const int tried = static_cast<int>(tried_keyframes.size());
  for (int index : tried_keyframes) {
    const Keyframe& keyframe = map.keyframes()[index];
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
    best.keyframe_id = c.keyframe_id;
    TakePose(result, c, &best);
  }
  // A pose from the descriptor matches, even one short of the thresholds, is a guess good enough
  // to look for the rest of the map where it puts them; the final pose and the checks below are
  // then on the guided matches.
  if (options.guided_radius_px > 0.0 && best_inliers >= options.guided_min_inliers) {
    std::vector<Eigen::Vector2d> frame_xy;
    rectifier.ToNormalized(frame.points, &frame_xy);
    const CameraIntrinsics& k = rectifier.intrinsics();
    const Correspondences guided = SearchByProjection(frame, frame_xy, map, best.cam_from_world, 0.5 * (k.fx + k.fy),
                                                      options.guided_radius_px, options.guided_max_distance);
    if (static_cast<int>(guided.points.size()) >= options.min_inliers) {
      std::vector<Eigen::Vector2d> xy;
      rectifier.ToNormalized(guided.pixels, &xy);
      const PnpResult result = pnp.Estimate(guided.points, xy, k);
      const int inliers = static_cast<int>(result.inliers.size());
      const int matches = static_cast<int>(guided.points.size());
      // The guided pose replaces the descriptor one when it passes the checks and that did not,
      // or when it has more inliers.
      auto passes = [&](int in, int m) { return in >= options.min_inliers && in >= options.min_inlier_ratio * m; };
      if (result.success &&
          ((passes(inliers, matches) && !passes(best_inliers, best_matches)) ||
           (inliers > best_inliers && passes(inliers, matches) == passes(best_inliers, best_matches)))) {
        best_inliers = inliers;
        best_matches = matches;
        TakePose(result, guided, &best);
      }
    }
  }
  best.matches = best_matches;
  const double ratio = best_matches > 0 ? static_cast<double>(best_inliers) / best_matches : 0.0;
  best.success = best_inliers >= options.min_inliers && ratio >= options.min_inlier_ratio;
  if (!best.success) {
    best.reason = absl::StrCat("relocalisation: at most ", most_matches, " descriptor matches and ", best_inliers,
                               " PnP inliers (of ", best_matches, " matches) against ", tried,
                               options.pool_keyframes ? " keyframes pooled; " : " keyframes; ", options.min_inliers,
                               " inliers and an inlier ratio of ", options.min_inlier_ratio, " needed");
  }
  return best;
}

}  // namespace marrt
