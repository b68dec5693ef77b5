// The revised poses of the frames before a map (thesis 4.4.6 PosEst, run backwards over the
// frames since the reference): when a map initialises, each frame kept since the initialisation
// reference is posed in it by PnP on its stored tracks, newest first. A frame the map's own
// points do not pose (in forward motion and turns the features of older frames have left the
// view by the time the map exists) is posed with the help of points triangulated from the
// frames already revised: each track a revised frame shares with a newer posed one (the live
// frame included) becomes a point when the pair sees it under enough parallax. Those points
// stay local; the map gets none of them. Complexity: O(F·T) for F frames of T tracks, plus one
// PnP a frame.
#pragma once

#include <cstdint>
#include <deque>
#include <unordered_map>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "server/core/camera/point_rectifier.h"
#include "server/core/understand/pnp_estimator.h"
#include "server/core/understand/triangulation.h"
#include "server/core/util/rigid3.h"

namespace marrt {

// A frame's tracks: (track id, pixel), and, once known, its pose.
struct WindowFrame {
  uint64_t sequence = 0;
  std::vector<std::pair<uint64_t, cv::Point2f>> pixels;
};

struct WindowRevision {
  uint64_t sequence = 0;
  Rigid3d cam_from_world;
};

struct WindowReviserInputs {
  const std::deque<WindowFrame>* frames = nullptr;  // oldest first; the live one excluded
  const WindowFrame* live = nullptr;                // the frame the map initialised on
  Rigid3d live_cam_from_world;
  const std::unordered_map<uint64_t, Eigen::Vector3d>* points_of_tracks = nullptr;  // the map's, by track id
  const PointRectifier* rectifier = nullptr;
  const PnpEstimator* pnp = nullptr;
  TriangulationChecks triangulation;
};

// The frames that could be posed, oldest first.
std::vector<WindowRevision> ReviseWindow(const WindowReviserInputs& in);

}  // namespace marrt
