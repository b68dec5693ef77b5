#include "server/core/map/loop_detector.h"

#include <algorithm>
#include <cmath>
#include <unordered_set>

#include <ceres/ceres.h>
#include <Eigen/Geometry>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "server/core/track/orb_describer.h"
#include "server/core/util/field_error.h"
#include "server/core/util/splitmix64.h"

namespace marrt {
namespace {

struct PointPair {
  uint64_t current_id = 0, old_id = 0;
  Eigen::Vector3d current_world, old_world;
  Eigen::Vector2d query_xy, matched_xy;         // where the query saw the current point, the old keyframe the old one
  const Rigid3d* old_cam_from_world = nullptr;  // the old keyframe that saw it (the candidate or a neighbour)
};

// old_from_current by Umeyama over the pairs `which`; nullopt for a degenerate set.
std::optional<Sim3d> Align(const std::vector<PointPair>& pairs, const std::vector<int>& which, bool with_scale) {
  Eigen::Matrix3Xd src(3, which.size()), dst(3, which.size());
  for (size_t i = 0; i < which.size(); ++i) {
    src.col(i) = pairs[which[i]].current_world;
    dst.col(i) = pairs[which[i]].old_world;
  }
  const Eigen::Matrix4d m = Eigen::umeyama(src, dst, with_scale);
  if (!m.allFinite()) return std::nullopt;
  const Eigen::Matrix3d sr = m.topLeftCorner<3, 3>();
  const double scale = sr.col(0).norm();
  if (!(scale > 1e-6) || !std::isfinite(scale)) return std::nullopt;
  return Sim3d(scale, Eigen::Quaterniond(Eigen::Matrix3d(sr / scale)), m.topRightCorner<3, 1>());
}

double ReprojectionPx(const Rigid3d& cam_from_world, const Eigen::Vector3d& point_world, const Eigen::Vector2d& xy,
                      double focal_px) {
  const Eigen::Vector3d x = cam_from_world * point_world;
  if (x.z() <= 1e-9) return 1e18;
  return focal_px * (x.head<2>() / x.z() - xy).norm();
}

std::vector<int> Inliers(const std::vector<PointPair>& pairs, const Sim3d& old_from_current, const Rigid3d& query_pose,
                         double max_error_px, double focal_px) {
  const Sim3d current_from_old = old_from_current.Inverse();
  std::vector<int> inliers;
  for (size_t i = 0; i < pairs.size(); ++i) {
    const PointPair& p = pairs[i];
    if (ReprojectionPx(*p.old_cam_from_world, old_from_current * p.current_world, p.matched_xy, focal_px) <=
            max_error_px &&
        ReprojectionPx(query_pose, current_from_old * p.old_world, p.query_xy, focal_px) <= max_error_px) {
      inliers.push_back(static_cast<int>(i));
    }
  }
  return inliers;
}

// Both ends of a pair reprojected through the similarity (x, y, z, w | t | log s).
struct PairCost {
  Eigen::Vector3d current_world, old_world;
  Eigen::Vector2d query_xy, matched_xy;
  Rigid3d query_cam_from_world, old_cam_from_world;

  template <typename T>
  bool operator()(const T* q_p, const T* t_p, const T* log_s, T* residual) const {
    using Vec3 = Eigen::Matrix<T, 3, 1>;
    const Eigen::Map<const Eigen::Quaternion<T>> q(q_p);
    const Eigen::Map<const Vec3> t(t_p);
    const T s = ceres::exp(log_s[0]);
    const Vec3 in_old = s * (q * current_world.cast<T>()) + t;  // the drifted point, moved
    const Vec3 in_current = (q.conjugate() * (old_world.cast<T>() - t)) / s;
    const Vec3 a = old_cam_from_world.rotation.cast<T>() * in_old + old_cam_from_world.translation.cast<T>();
    const Vec3 b = query_cam_from_world.rotation.cast<T>() * in_current + query_cam_from_world.translation.cast<T>();
    residual[0] = a.x() / a.z() - T(matched_xy.x());
    residual[1] = a.y() / a.z() - T(matched_xy.y());
    residual[2] = b.x() / b.z() - T(query_xy.x());
    residual[3] = b.y() / b.z() - T(query_xy.y());
    return true;
  }
};

// The rotation and translation that minimise the inliers' reprojection errors in both
// keyframes, from `start` (its scale kept).
Sim3d RefineOnReprojection(const std::vector<PointPair>& pairs, const std::vector<int>& inliers,
                           const Rigid3d& query_pose, const Sim3d& start, double focal_px) {
  double q[4] = {start.rotation.x(), start.rotation.y(), start.rotation.z(), start.rotation.w()};
  double t[3] = {start.translation.x(), start.translation.y(), start.translation.z()};
  double log_s = std::log(start.scale);
  ceres::Problem problem;
  for (int i : inliers) {
    const PointPair& p = pairs[i];
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<PairCost, 4, 4, 3, 1>(
            new PairCost{p.current_world, p.old_world, p.query_xy, p.matched_xy, query_pose, *p.old_cam_from_world}),
        new ceres::CauchyLoss(2.0 / focal_px), q, t, &log_s);
  }
  problem.SetManifold(q, new ceres::EigenQuaternionManifold);
  // The scale stays Umeyama's: two views from about the same place (a place seen again) see
  // every point on the same rays after a scaling about that place, so reprojection cannot tell.
  problem.SetParameterBlockConstant(&log_s);
  ceres::Solver::Options solver;
  solver.max_num_iterations = 20;
  solver.num_threads = 1;
  solver.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  if (!summary.IsSolutionUsable() || !std::isfinite(log_s)) return start;
  return Sim3d(std::exp(log_s), Eigen::Quaterniond(q[3], q[0], q[1], q[2]), Eigen::Vector3d(t[0], t[1], t[2]));
}

}  // namespace

absl::Status LoopDetectorOptions::Check() const {
  if (min_keyframe_gap < 1) return InvalidField("min_keyframe_gap", "must be positive");
  if (max_shared_points < 0) return InvalidField("max_shared_points", "must be >= 0");
  if (candidates < 1) return InvalidField("candidates", "must be positive");
  if (!(min_score >= 0.0 && min_score <= 1.0)) return InvalidField("min_score", "must be in [0, 1]");
  if (max_distance < 0 || max_distance > 256) return InvalidField("max_distance", "must be in [0, 256]");
  if (!(ratio > 0.0 && ratio <= 1.0)) return InvalidField("ratio", "must be in (0, 1]");
  if (min_inliers < 3) return InvalidField("min_inliers", "must be at least 3");
  if (min_matches < min_inliers) return InvalidField("min_matches", "must be at least min_inliers");
  if (!(max_error_px > 0.0)) return InvalidField("max_error_px", "must be positive");
  if (neighbour_keyframes < 0) return InvalidField("neighbour_keyframes", "must be >= 0");
  if (neighbour_shared_points < 1) return InvalidField("neighbour_shared_points", "must be positive");
  if (ransac_iterations < 1) return InvalidField("ransac_iterations", "must be positive");
  return absl::OkStatus();
}

std::optional<LoopCandidate> DetectLoop(const Map& map, const PlaceIndex& index, uint64_t query_id,
                                        const LoopDetectorOptions& options, double focal_px, std::string* why) {
  std::string unused;
  if (why == nullptr) why = &unused;
  const Keyframe* query = map.FindKeyframe(query_id);
  if (query == nullptr) {
    *why = "the keyframe has left the map";
    return std::nullopt;
  }
  // Excluded: the newest keyframes and those sharing points with the query.
  std::unordered_set<uint64_t> excluded;
  const std::deque<Keyframe>& keyframes = map.keyframes();
  for (size_t k = keyframes.size() > static_cast<size_t>(options.min_keyframe_gap)
                      ? keyframes.size() - options.min_keyframe_gap
                      : 0;
       k < keyframes.size(); ++k) {
    excluded.insert(keyframes[k].id);
  }
  for (uint64_t id : map.Covisible(query_id, std::max(1, options.max_shared_points))) excluded.insert(id);

  std::vector<PlaceMatch> places = index.Query(index.Describe(query->descriptors), index.size());
  std::vector<PlaceMatch> candidates;
  for (const PlaceMatch& m : places) {
    if (excluded.count(m.keyframe_id) || m.score < options.min_score || !map.FindKeyframe(m.keyframe_id)) continue;
    candidates.push_back(m);
    if (static_cast<int>(candidates.size()) >= options.candidates) break;
  }
  if (candidates.empty()) {
    *why = "no older place looks like this one";
    return std::nullopt;
  }

  std::optional<LoopCandidate> best;
  std::vector<std::string> rejected;
  for (const PlaceMatch& place : candidates) {
    // The old side: the candidate's points and its covisible neighbours' (nearest in time
    // first), each point once, seen where the keyframe that describes it first here saw it.
    std::vector<const Keyframe*> old_side = {map.FindKeyframe(place.keyframe_id)};
    std::vector<uint64_t> neighbours = map.Covisible(place.keyframe_id, options.neighbour_shared_points);
    std::sort(neighbours.begin(), neighbours.end(), [&](uint64_t a, uint64_t b) {
      const uint64_t da = a > place.keyframe_id ? a - place.keyframe_id : place.keyframe_id - a;
      const uint64_t db = b > place.keyframe_id ? b - place.keyframe_id : place.keyframe_id - b;
      return da != db ? da < db : a < b;
    });
    for (uint64_t id : neighbours) {
      if (static_cast<int>(old_side.size()) > options.neighbour_keyframes) break;
      if (!excluded.count(id)) old_side.push_back(map.FindKeyframe(id));
    }
    cv::Mat old_descriptors;
    std::vector<std::pair<const Keyframe*, int>> old_rows;
    std::unordered_set<uint64_t> old_points;
    for (const Keyframe* k : old_side) {
      for (size_t i = 0; i < k->point_ids.size(); ++i) {
        if (!old_points.insert(k->point_ids[i]).second) continue;
        old_descriptors.push_back(k->descriptors.row(static_cast<int>(i)));
        old_rows.emplace_back(k, static_cast<int>(i));
      }
    }
    std::vector<PointPair> pairs;
    for (const DescriptorMatch& m :
         MatchDescriptors(query->descriptors, old_descriptors, options.max_distance, options.ratio)) {
      const auto& [old_keyframe, row] = old_rows[m.train];
      const uint64_t current_id = query->point_ids[m.query], old_id = old_keyframe->point_ids[row];
      if (current_id == old_id || !map.HasPoint(current_id) || !map.HasPoint(old_id)) continue;
      pairs.push_back({current_id, old_id, map.Point(current_id), map.Point(old_id), query->xy[m.query],
                       old_keyframe->xy[row], &old_keyframe->cam_from_world});
    }
    if (static_cast<int>(pairs.size()) < options.min_matches) {
      rejected.push_back(absl::StrCat("keyframe ", place.keyframe_id, ": ", pairs.size(), " matches"));
      continue;
    }
    uint64_t rng = options.seed ^ (query_id * 0x9E3779B97F4A7C15ull) ^ place.keyframe_id;
    std::vector<int> best_inliers;
    const int n = static_cast<int>(pairs.size());
    for (int it = 0; it < options.ransac_iterations; ++it) {
      std::vector<int> sample;
      while (sample.size() < 3) {
        const int i = static_cast<int>(NextSplitMix64(&rng) % n);
        if (std::find(sample.begin(), sample.end(), i) == sample.end()) sample.push_back(i);
      }
      const std::optional<Sim3d> s = Align(pairs, sample, !map.scale_is_metric());
      if (!s) continue;
      std::vector<int> inliers = Inliers(pairs, *s, query->cam_from_world, options.max_error_px, focal_px);
      if (inliers.size() > best_inliers.size()) best_inliers = std::move(inliers);
    }
    std::optional<Sim3d> refined;
    if (static_cast<int>(best_inliers.size()) >= 3) {
      refined = Align(pairs, best_inliers, !map.scale_is_metric());
      if (refined) {
        refined = RefineOnReprojection(pairs, best_inliers, query->cam_from_world, *refined, focal_px);
        best_inliers = Inliers(pairs, *refined, query->cam_from_world, options.max_error_px, focal_px);
      }
    }
    if (!refined || static_cast<int>(best_inliers.size()) < options.min_inliers) {
      rejected.push_back(absl::StrCat("keyframe ", place.keyframe_id, ": ", best_inliers.size(), " of ", pairs.size(),
                                      " matches agree"));
      continue;
    }
    if (best && best->point_pairs.size() >= best_inliers.size()) continue;
    LoopCandidate found;
    found.query_keyframe = query_id;
    found.matched_keyframe = place.keyframe_id;
    found.score = place.score;
    found.old_from_current_world = *refined;
    for (int i : best_inliers) found.point_pairs.emplace_back(pairs[i].current_id, pairs[i].old_id);
    best = std::move(found);
  }
  if (!best) *why = absl::StrCat("no candidate passed the geometric check (", absl::StrJoin(rejected, "; "), ")");
  return best;
}

}  // namespace marrt
