// Loop detection (beyond the thesis; ORB-SLAM's loop candidates and Sim(3) check): the newest
// keyframe's bag of words (place_index.h) is scored against every older keyframe that is not
// among its covisible ones or the newest few; the best-scoring candidates are checked by
// geometry. The query's descriptors are matched to each candidate's (mutual nearest within a
// Hamming distance, Lowe's ratio), each match pairing two map points — the one the query sees,
// placed by tracking since the loop began and so carrying its drift, and the one the candidate
// (or one of its covisible neighbours, pooled with it) saw when the place was first mapped. RANSAC over those 3-D–3-D
// pairs (Umeyama on three, with scale unless the map is metric) finds the similarity old_from_current_world that puts
// the drifted points back where the candidate saw them; a pair is an inlier when both points
// reproject within max_error_px of where the other keyframe saw them. The winner's rotation and
// translation are refined on its inliers' reprojection errors in both keyframes
// (Levenberg–Marquardt, Cauchy loss); its scale is the 3-D fit's, which reprojection from about
// the same place cannot observe.
// Complexity: one Query, then per candidate O(n·m) descriptor matching and O(R·P) RANSAC.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "server/core/map/map.h"
#include "server/core/map/place_index.h"
#include "server/core/util/sim3.h"

namespace marrt {

struct LoopDetectorOptions {
  // Candidates are older than the newest `min_keyframe_gap` keyframes and share fewer than
  // `max_shared_points` points with the query (else tracking already connects them).
  int min_keyframe_gap = 8;
  int max_shared_points = 10;
  int candidates = 4;        // best place matches checked by geometry
  double min_score = 0.015;  // place similarity a candidate needs (place_index.h)
  // A candidate's points are pooled with those of up to `neighbour_keyframes` keyframes that
  // share `neighbour_shared_points` with it: a keyframe describes only the corners it tracked,
  // and the same place seen again is tracked on other corners.
  int neighbour_keyframes = 4;
  int neighbour_shared_points = 15;
  int max_distance = 64;  // descriptor matching (Hamming bits)
  double ratio = 0.8;
  int min_matches = 20;  // 3-D–3-D pairs before RANSAC is tried
  int min_inliers = 15;
  double max_error_px = 3.0;
  int ransac_iterations = 300;
  uint64_t seed = 1;
  absl::Status Check() const;
};

struct LoopCandidate {
  uint64_t query_keyframe = 0;    // the newest keyframe, which sees the place again
  uint64_t matched_keyframe = 0;  // the older keyframe that mapped it
  double score = 0.0;             // place similarity
  Sim3d old_from_current_world;   // moves the drifted points onto the old ones
  // Inlier pairs: (point the query sees, the old point it is), by id.
  std::vector<std::pair<uint64_t, uint64_t>> point_pairs;
};

// The loop the newest keyframe `query_id` closes, if any; `why` (optional) says why not.
std::optional<LoopCandidate> DetectLoop(const Map& map, const PlaceIndex& index, uint64_t query_id,
                                        const LoopDetectorOptions& options, double focal_px, std::string* why);

}  // namespace marrt
