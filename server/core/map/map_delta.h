// The map as an output (issue 16, outputs.map; beyond the thesis, like stella_vslam's viewer):
// what changed in a session's map since the previous update on the stream, so that a client can
// hold a copy — keyframe poses, and map points with id, position, colour and how many keyframes
// observe them — without the server sending the whole map each time.
//
// The builder remembers what it sent; each Update compares the map against that: new or moved
// keyframes and points (moved: by more than `move_tolerance` of the point's distance from the
// world origin, or of 1 map unit near it) are sent, so are points whose observation count
// changed, and ids no longer in the map are listed as removed. A point's colour is taken once,
// when it is first sent, from the frame at the pixel where the frame's pose projects it (grey where
// it falls outside or the frame has no pose; lens distortion and occlusion are ignored for this).
// At most `max_points` points go in one update, never-sent points first, then those whose last
// update is oldest (so none waits forever); the rest follow from the very next frame (`truncated`).
// Complexity: O(N + K) per update for N points and K keyframes in the map.
// Not thread-safe: one session's worker thread.
#pragma once

#include <cstdint>
#include <optional>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "absl/status/status.h"
#include "server/core/camera/camera_intrinsics.h"
#include "server/core/map/map.h"
#include "server/core/util/rigid3.h"

namespace marrt {

struct MapDeltaOptions {
  int every_n_frames = 10;       // an update on every n-th frame (and on the next one while truncated)
  int max_points = 4096;         // points in one update
  double move_tolerance = 1e-3;  // relative: what counts as a moved point or keyframe
  absl::Status Check() const;    // errors name the field
};

struct MapPointUpdate {
  uint64_t id = 0;
  Eigen::Vector3d position_world;
  uint32_t rgb = 0x808080;  // 0xRRGGBB
  int observations = 0;     // keyframes describing the point
};

struct MapKeyframeUpdate {
  uint64_t id = 0;
  Rigid3d world_from_cam;
};

struct MapDelta {
  std::vector<MapKeyframeUpdate> keyframes;  // added or moved
  std::vector<uint64_t> removed_keyframes;
  std::vector<MapPointUpdate> points;  // added, moved, or observed by more or fewer keyframes
  std::vector<uint64_t> removed_points;
  int total_keyframes = 0;  // in the client's copy once this delta is applied
  int total_points = 0;
  bool truncated = false;  // more points changed than one update carries
};

class MapDeltaBuilder {
 public:
  explicit MapDeltaBuilder(const MapDeltaOptions& options) : options_(options) {}

  // Counts a frame; true on the frames an update is due (every n-th, and right after a truncated one).
  bool Due() { return frames_++ % options_.every_n_frames == 0 || truncated_; }

  // The delta from what was sent to `map`. `cam_from_world` (the frame's pose, if any) and the
  // frame (`bgr` if not empty, else `gray`) colour the points sent for the first time.
  MapDelta Update(const Map& map, const CameraIntrinsics& camera, const std::optional<Rigid3d>& cam_from_world,
                  const cv::Mat& bgr, const cv::Mat& gray);

 private:
  struct SentPoint {
    Eigen::Vector3d position;
    uint32_t rgb;
    int observations;
    uint64_t update;  // the update that last sent it
  };
  uint32_t ColourAt(const Eigen::Vector3d& point_world, const CameraIntrinsics& camera,
                    const std::optional<Rigid3d>& cam_from_world, const cv::Mat& bgr, const cv::Mat& gray) const;
  bool Moved(const Eigen::Vector3d& before, const Eigen::Vector3d& now) const;

  MapDeltaOptions options_;
  uint64_t frames_ = 0;
  uint64_t updates_ = 0;
  bool truncated_ = false;
  std::unordered_map<uint64_t, SentPoint> sent_points_;
  std::unordered_map<uint64_t, Rigid3d> sent_keyframes_;  // world_from_cam
};

}  // namespace marrt
