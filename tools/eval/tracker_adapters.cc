#include "tools/eval/tracker_adapters.h"

namespace marrt::eval {

TrackFunction TrackWith(TrackingPipeline* pipeline) {
  return [pipeline](const cv::Mat& gray, double timestamp_s) {
    FrameReport report = pipeline->Process(gray, timestamp_s);
    TrackedFrame out;
    out.has_pose = report.has_pose;
    out.world_from_cam = report.world_from_cam;
    out.timings = std::move(report.timings);
    out.state = TrackingStateName(report.state);
    out.note = std::move(report.note);
    if (!report.loop_note.empty()) out.note = out.note.empty() ? report.loop_note : out.note + "; " + report.loop_note;
    out.tracked = report.tracked;
    out.inliers = report.inliers;
    out.map_points = report.map_points;
    for (const RevisedPose& r : report.revised_poses) {
      out.revised.push_back({static_cast<int>(report.sequence - r.sequence), r.world_from_cam});
    }
    return out;
  };
}

TrackFunction TrackWith(OpenCvVoBaseline* baseline) {
  return [baseline](const cv::Mat& gray, double /*timestamp_s*/) {
    OpenCvVoFrame frame = baseline->Process(gray);
    TrackedFrame out;
    out.has_pose = frame.has_pose;
    out.world_from_cam = frame.world_from_cam;
    out.timings = std::move(frame.timings);
    out.state = std::move(frame.state);
    out.note = std::move(frame.note);
    out.tracked = frame.tracked;
    out.inliers = frame.inliers;
    out.map_points = frame.map_points;
    return out;
  };
}

OpenCvVoOptions BaselineOptionsLike(const PipelineOptions& options) {
  OpenCvVoOptions o;
  o.max_features = options.features.max_features;
  o.quality_level = options.features.quality_level;
  o.min_distance_px = options.features.min_distance_px;
  o.block_size = options.features.block_size;
  o.window_px = options.matcher.window_px;
  o.levels = options.matcher.levels;
  o.max_iterations = options.matcher.max_iterations;
  o.epsilon = options.matcher.epsilon;
  o.max_forward_backward_px = options.matcher.max_forward_backward_px;
  o.min_init_parallax_px = options.min_init_parallax_px;
  o.min_init_track_ratio = options.min_init_track_ratio;
  o.min_init_correspondences = options.initializer.min_correspondences;
  o.essential_threshold_px = options.initializer.ransac_threshold_px;
  o.min_init_inliers = options.initializer.min_inliers;
  o.min_init_median_parallax_deg = options.initializer.min_parallax_deg;
  o.max_reprojection_px = options.initializer.max_reprojection_px;
  o.pnp_reprojection_px = options.pnp.reprojection_px;
  o.min_pnp_inliers = options.pnp.min_inliers;
  o.min_triangulation_parallax_deg = options.min_triangulation_parallax_deg;
  o.redetect_fraction = options.keyframe_tracked_ratio;
  return o;
}

}  // namespace marrt::eval
