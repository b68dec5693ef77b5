#include "server/core/pipeline/pipeline_options.h"
#include "server/core/util/field_error.h"

#include "server/core/util/status_macros.h"

namespace marrt {

absl::Status PipelineOptions::Check() const {
  MARRT_RETURN_IF_ERROR(preprocess.Check());
  MARRT_RETURN_IF_ERROR(features.Check());
  MARRT_RETURN_IF_ERROR(matcher.Check());
  MARRT_RETURN_IF_ERROR(anchor.Check());
  MARRT_RETURN_IF_ERROR(initializer.Check());
  MARRT_RETURN_IF_ERROR(pnp.Check());
  if (!(min_init_parallax_px >= 0.0 && min_init_parallax_px < 1000.0)) {
    return InvalidField("tracker.min_init_parallax_px", "must lie in [0, 1000)");
  }
  if (min_init_reference_tracks < initializer.min_correspondences || min_init_reference_tracks > 100000) {
    return InvalidField("min_init_reference_tracks", "must lie in [initializer.min_correspondences, 100000]");
  }
  if (!(min_init_track_ratio > 0.0 && min_init_track_ratio < 1.0)) {
    return InvalidField("min_init_track_ratio", "must lie in (0, 1)");
  }
  MARRT_RETURN_IF_ERROR(rotation_only.Check());
  if (max_backfill_frames < 0) return InvalidField("max_backfill_frames", "must be >= 0 (0: none)");
  if (!(min_triangulation_parallax_deg > 0.0))
    return InvalidField("min_triangulation_parallax_deg", "must be positive");
  if (!(max_triangulation_reprojection_px > 0.0)) {
    return InvalidField("max_triangulation_reprojection_px", "must be positive");
  }
  if (!(keyframe_baseline_ratio >= 0.0)) return InvalidField("keyframe_baseline_ratio", "must be >= 0 (0: off)");
  if (!(keyframe_tracked_ratio > 0.0 && keyframe_tracked_ratio <= 1.0)) {
    return InvalidField("keyframe_tracked_ratio", "must lie in (0, 1]");
  }
  if (!(keyframe_capacity_ratio > 0.0 && keyframe_capacity_ratio <= 1.0)) {
    return InvalidField("keyframe_capacity_ratio", "must lie in (0, 1]");
  }
  if (max_keyframes < 2) return InvalidField("max_keyframes", "must be at least 2");
  MARRT_RETURN_IF_ERROR(culling.Check());
  MARRT_RETURN_IF_ERROR(relocalizer.Check());
  if (relocalization_features_factor < 1) return InvalidField("relocalization_features_factor", "must be at least 1");
  if (!(relocalization_min_distance_px >= 1.0)) {
    return InvalidField("relocalization_min_distance_px", "must be at least 1");
  }
  MARRT_RETURN_IF_ERROR(map_archive.Check());
  MARRT_RETURN_IF_ERROR(bundle_adjustment.Check());
  MARRT_RETURN_IF_ERROR(loop_closer.Check());
  if (scale_refine_frames < 0 || scale_refine_frames > 1000) {
    return InvalidField("scale_refine_frames", "must lie in [0, 1000] (0: off)");
  }
  if (max_reexpressed_poses < 0 || max_reexpressed_poses > 100000) {
    return InvalidField("max_reexpressed_poses", "must lie in [0, 100000] (0: none)");
  }
  return scale.Check();
}

}  // namespace marrt
