// Relocalisation (thesis 4.3.3 / 4.4.7: recovering from a tracking loss without resetting the
// map): the lost frame's corners (found by the tracker's own FeEx, described by ORB) are matched
// against the descriptors of some keyframes (map.h: the newest, and some spread over
// the older ones), and the matches whose map points still exist give 2-D–3-D
// correspondences for the robust PnP (pnp_estimator.h: P3P in the session's scheme, LM
// refinement). The keyframe whose matches give the most PnP inliers wins; its inliers become the
// tracker's features again. Guided matching then looks for every point the map's keyframes
// describe where that pose projects it (ORB-SLAM's search by projection) and estimates the pose
// again on those matches: points whose descriptors matched another corner better, or only an
// older keyframe's view, come back, so a frame far from the newest keyframes still finds enough.
// The frame's description (DescribeFrame) is separate from the matching, so one description
// serves every map a frame is tried against (map_archive.h).
// Complexity: O(w·h) for the corners, O(n·m) per keyframe tried to match n against m
// descriptors, O(P·c) to look for P map points among the c corners near each, plus the PnPs.
#pragma once

#include <string>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "absl/status/status.h"
#include "server/core/camera/point_rectifier.h"
#include "server/core/map/map.h"
#include "server/core/track/feature_extractor.h"
#include "server/core/track/orb_describer.h"
#include "server/core/understand/pnp_estimator.h"

namespace marrt {

struct RelocalizerOptions {
  // Keyframes whose descriptors are matched: the newest half of them, the rest spread over the
  // older keyframes (KeyframesTried).
  int keyframes_tried = 8;
  int min_matches = 25;  // descriptor matches a keyframe needs before PnP is tried
  int min_inliers = 20;  // PnP inliers to accept the pose
  // PnP inliers / 2-D–3-D matches of the winning keyframe: random matches (another scene) give
  // a low ratio even when a few of them happen to agree on a pose. 0: not checked.
  double min_inlier_ratio = 0.0;
  // One PnP on the matches of all the tried keyframes pooled (each frame corner and each map
  // point used once, by the nearest descriptor) instead of one per keyframe: more matches
  // when the frame sees the scene from between or beyond the keyframes.
  bool pool_keyframes = false;
  // Guided matching: once the descriptor matches give a PnP pose with guided_min_inliers, every
  // map point the keyframes describe is looked for within guided_radius_px of where that pose
  // projects it (descriptor within guided_max_distance bits), and the pose is estimated again
  // on those matches; the checks above apply to the result. 0: off.
  double guided_radius_px = 8.0;
  int guided_max_distance = 64;
  int guided_min_inliers = 12;
  absl::Status Check() const;
};

struct Relocalization {
  bool success = false;
  std::string reason;
  Rigid3d cam_from_world;
  uint64_t keyframe_id = 0;  // the winning keyframe (pooled: the one most of the matches came from)
  int matches = 0;           // the winning 2-D–3-D matches (the PnP's input)
  // The PnP inliers: where the frame sees each map point.
  std::vector<cv::Point2f> pixels;
  std::vector<uint64_t> point_ids;
};

// Indices into a map of `keyframes` keyframes (oldest first) of the `tried` ones matched against:
// all when there are no more; else the newest ceil(tried / 2), then the others spread evenly
// over the older keyframes down to the oldest.
std::vector<int> KeyframesTried(int keyframes, int tried);

// The frame's corners found as the keyframes' were (the tracker's detector), ORB-described.
OrbFeatures DescribeFrame(const cv::Mat& gray, const FeatureExtractor& extractor);

Relocalization Relocalize(const OrbFeatures& frame, const Map& map, const PointRectifier& rectifier,
                          const PnpEstimator& pnp, const RelocalizerOptions& options);

// DescribeFrame, then Relocalize.
Relocalization Relocalize(const cv::Mat& gray, const Map& map, const FeatureExtractor& extractor,
                          const PointRectifier& rectifier, const PnpEstimator& pnp, const RelocalizerOptions& options);

}  // namespace marrt
