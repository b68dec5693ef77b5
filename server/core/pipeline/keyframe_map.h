// The map's keyframes (thesis 4.4.7, "Map"; 5.3): the frames where the tracker took new features,
// each with its pose and the ORB descriptors of the map points it observed. They outlive the
// tracks: when KLT loses the scene the map points they describe are kept, so relocalisation
// (relocalizer.h) can match a later frame against them, and they are what local bundle
// adjustment and a joining camera work on. Covisibility: two keyframes are covisible when they
// observe enough of the same points. The newest `max_keyframes` are kept.
// Complexity: Add O(P) for P points of the keyframe; References O(1); Covisible O(K·P).
#pragma once

#include <cstdint>
#include <deque>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "server/core/util/rigid3.h"

namespace marrt {

struct Keyframe {
  uint64_t id = 0;
  Rigid3d cam_from_world;
  std::vector<uint64_t> point_ids;  // row i of `descriptors` describes point_ids[i]
  std::vector<cv::Point2f> pixels;  // where the keyframe saw them
  std::vector<Eigen::Vector2d> xy;  // the same, normalised and undistorted (bundle adjustment)
  cv::Mat descriptors;              // ORB, CV_8U, 32 bytes a row
};

class KeyframeMap {
 public:
  explicit KeyframeMap(int max_keyframes) : max_keyframes_(max_keyframes) {}

  // Adds a keyframe (its id is assigned here) and returns the points no keyframe refers to any
  // more once the oldest beyond max_keyframes is dropped.
  std::vector<uint64_t> Add(Keyframe keyframe);
  const std::deque<Keyframe>& keyframes() const { return keyframes_; }
  Keyframe* Find(uint64_t id);
  bool empty() const { return keyframes_.empty(); }
  // Whether some keyframe describes the point (the map must keep it).
  bool References(uint64_t point_id) const { return references_.count(point_id) > 0; }
  // Keyframe ids sharing at least `min_shared` points with the keyframe `id`.
  std::vector<uint64_t> Covisible(uint64_t id, int min_shared) const;
  // Removes the points from every keyframe that describes them (culled map points).
  void Forget(const std::vector<uint64_t>& point_ids);
  // Multiplies the keyframes' positions by `s` (the map's unit changed).
  void Rescale(double s);
  void Clear();

 private:
  int max_keyframes_;
  uint64_t next_id_ = 1;
  std::deque<Keyframe> keyframes_;
  std::unordered_map<uint64_t, int> references_;  // point id -> keyframes describing it
};

}  // namespace marrt
