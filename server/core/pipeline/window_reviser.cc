#include "server/core/pipeline/window_reviser.h"

#include <algorithm>

namespace marrt {
namespace {

// The newest posed view of a track so far: the widest baseline to a frame older than it.
struct View {
  Rigid3d cam_from_world;
  Eigen::Vector2d xy;
};

}  // namespace

std::vector<WindowRevision> ReviseWindow(const WindowReviserInputs& in) {
  std::vector<WindowRevision> revised;
  std::unordered_map<uint64_t, Eigen::Vector3d> local;  // points triangulated here, by track id
  std::unordered_map<uint64_t, View> newest_view;
  const auto remember = [&](const WindowFrame& frame, const Rigid3d& cam_from_world) {
    for (const auto& [track_id, pixel] : frame.pixels) {
      newest_view.emplace(track_id, View{cam_from_world, in.rectifier->ToNormalized(pixel)});  // first = newest
    }
  };
  remember(*in.live, in.live_cam_from_world);
  const std::deque<WindowFrame>& frames = *in.frames;
  for (auto frame = frames.rbegin(); frame != frames.rend(); ++frame) {
    std::vector<Eigen::Vector3d> points;
    std::vector<cv::Point2f> pixels;
    for (const auto& [track_id, pixel] : frame->pixels) {
      auto it = in.points_of_tracks->find(track_id);
      if (it == in.points_of_tracks->end()) {
        it = local.find(track_id);
        if (it == local.end()) continue;
      }
      points.push_back(it->second);
      pixels.push_back(pixel);
    }
    std::vector<Eigen::Vector2d> xy;
    in.rectifier->ToNormalized(pixels, &xy);
    const PnpResult pnp = in.pnp->Estimate(points, xy, in.rectifier->intrinsics());
    if (!pnp.success) continue;
    revised.push_back({frame->sequence, pnp.cam_from_world});
    // Tracks this frame shares with a newer posed one, without a point yet: triangulated.
    for (const auto& [track_id, pixel] : frame->pixels) {
      if (in.points_of_tracks->count(track_id) || local.count(track_id)) continue;
      const auto view = newest_view.find(track_id);
      if (view == newest_view.end()) continue;
      const auto x = TriangulateChecked(pnp.cam_from_world, view->second.cam_from_world,
                                        in.rectifier->ToNormalized(pixel), view->second.xy, in.triangulation);
      if (x) local.emplace(track_id, *x);
    }
    remember(*frame, pnp.cam_from_world);
  }
  std::reverse(revised.begin(), revised.end());
  return revised;
}

}  // namespace marrt
