// One map of the scene (thesis 4.4.7, "Map"; 5.3): its points in the map's world frame, its
// keyframes (the frames where the tracker took new features, each with its pose and the ORB
// descriptors of the points it observed), how often PnP rejected tracks of each described point,
// whether its unit is the metre, and the ids of all of these. The algorithms that read or change
// a map live beside it: relocalisation (relocalizer.h), culling (map_point_culler.h), local
// bundle adjustment (local_bundle_adjuster.h), the archive of maps left at shot boundaries
// (map_archive.h) and the snapshot a joining camera takes (shared_map.h). An archived map and a
// snapshot are Maps too, holding only what a keyframe describes (Described()).
//
// Points outlive the tracks that made them while a keyframe describes them: when KLT loses the
// scene they are kept for relocalisation, bundle adjustment and joining cameras. A point no
// keyframe describes lives only while a track follows it (ReleasePoint when the track ends).
// Two keyframes are covisible when they observe enough of the same points. The newest
// `max_keyframes` keyframes are kept.
// Complexity: AddKeyframe O(P) for P points of the keyframe; Describes O(1); Covisible O(K·P);
// Described O(N) for N points.
// Not thread-safe: a map belongs to one pipeline (a snapshot is shared read-only).
#pragma once

#include <cstdint>
#include <deque>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "server/core/util/rigid3.h"

namespace marrt {

struct Keyframe {
  uint64_t id = 0;
  uint64_t sequence = 0;  // the frame it was made at (FrameReport::sequence)
  Rigid3d cam_from_world;
  std::vector<uint64_t> point_ids;  // row i of `descriptors` describes point_ids[i]
  std::vector<cv::Point2f> pixels;  // where the keyframe saw them
  std::vector<Eigen::Vector2d> xy;  // the same, normalised and undistorted (bundle adjustment)
  cv::Mat descriptors;              // ORB, CV_8U, 32 bytes a row
};

class Map {
 public:
  using PointTable = std::unordered_map<uint64_t, Eigen::Vector3d>;

  explicit Map(int max_keyframes = 2) : max_keyframes_(max_keyframes) {}

  // --- points, in this map's world frame ---
  // Adds a point and returns its id (unique in this map and in every map it was Adopt()ed from).
  uint64_t AddPoint(const Eigen::Vector3d& point_world);
  bool HasPoint(uint64_t id) const { return points_world_.count(id) > 0; }
  // The point's position; the id must exist.
  const Eigen::Vector3d& Point(uint64_t id) const { return points_world_.at(id); }
  const PointTable& points_world() const { return points_world_; }
  // Moves the point if it still exists (a bundle adjustment's result).
  void MovePoint(uint64_t id, const Eigen::Vector3d& point_world);
  int num_points() const { return static_cast<int>(points_world_.size()); }
  // A track that followed the point ended: the point goes unless a keyframe describes it.
  void ReleasePoint(uint64_t id);
  // PnP rejected a track of the point; counted only while a keyframe describes it (culling).
  void CountRejection(uint64_t id);
  const std::unordered_map<uint64_t, int>& rejections() const { return rejections_; }
  // Removes the points everywhere: from the keyframes that describe them and from the map.
  void RemovePoints(const std::vector<uint64_t>& ids);
  // The two points are one (loop closure found the place again): the keyframes that describe
  // `from` describe `into` instead, and `from` leaves the map. Both ids must exist.
  void MergePoint(uint64_t from, uint64_t into);

  // --- keyframes, oldest first ---
  // Adds a keyframe (its id is assigned here) and returns that id. When the oldest beyond
  // max_keyframes is dropped, the points no keyframe describes any more and no track follows
  // (not in `tracked`) leave the map.
  uint64_t AddKeyframe(Keyframe keyframe, const std::unordered_set<uint64_t>& tracked);
  const std::deque<Keyframe>& keyframes() const { return keyframes_; }
  Keyframe* FindKeyframe(uint64_t id);
  const Keyframe* FindKeyframe(uint64_t id) const;
  bool empty() const { return keyframes_.empty(); }
  // Whether some keyframe describes the point (the map must keep it).
  bool Describes(uint64_t point_id) const { return references_.count(point_id) > 0; }
  // How many keyframes describe the point (0 for a point only a track follows).
  int Observations(uint64_t point_id) const {
    const auto it = references_.find(point_id);
    return it == references_.end() ? 0 : it->second;
  }
  // Keyframe ids sharing at least `min_shared` points with the keyframe `id`.
  std::vector<uint64_t> Covisible(uint64_t id, int min_shared) const;
  // Keyframes this map made (FrameReport::keyframes), which may exceed those kept.
  int keyframes_made() const { return keyframes_made_; }
  void CountKeyframes(int n) { keyframes_made_ += n; }

  // --- unit ---
  // Multiplies every length (points, keyframe positions) by `s`: the unit became the metre.
  void Rescale(double s);
  bool scale_is_metric() const { return scale_is_metric_; }
  // Re-expresses the map in another world frame: points and keyframe poses (the unit unchanged).
  void Transform(const Rigid3d& new_from_old);

  // --- whole-map operations ---
  // A copy with the keyframes and only the points they describe (no rejection counts): what an
  // archived map or a joining camera's snapshot keeps, since nothing else can be matched later.
  Map Described() const;
  // Replaces this map's contents with `other`'s; new points get ids above both maps' (a joined
  // map numbers its points itself).
  void Adopt(Map other);
  // Empties the map (a new map in a new unit) but keeps numbering points where it was.
  void Clear();

  // Archive id (map_archive.h); 0 while not archived.
  uint64_t archive_id = 0;

 private:
  int max_keyframes_;
  uint64_t next_point_id_ = 1;
  uint64_t next_keyframe_id_ = 1;
  PointTable points_world_;
  std::unordered_map<uint64_t, int> rejections_;  // PnP rejections of points a keyframe describes
  std::deque<Keyframe> keyframes_;
  std::unordered_map<uint64_t, int> references_;  // point id -> keyframes describing it
  int keyframes_made_ = 0;
  bool scale_is_metric_ = false;
};

}  // namespace marrt
