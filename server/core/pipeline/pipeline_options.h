// Options of one session's pipeline: one struct per stage, gathered here, with defaults and a
// Check() that names the bad field. The session's open message maps onto these one to one
// (server/service/session_config_proto.cc).
#pragma once

#include <cstdint>
#include <optional>

#include "absl/status/status.h"
#include "server/core/map/local_bundle_adjuster.h"
#include "server/core/map/loop_closer.h"
#include "server/core/map/map_archive.h"
#include "server/core/map/map_point_culler.h"
#include "server/core/map/relocalizer.h"
#include "server/core/pipeline/frame_preprocessor.h"
#include "server/core/pipeline/scale_calibrator.h"
#include "server/core/track/anchored_refiner.h"
#include "server/core/track/feature_extractor.h"
#include "server/core/track/feature_matcher.h"
#include "server/core/understand/pnp_estimator.h"
#include "server/core/understand/pure_rotation_estimator.h"
#include "server/core/understand/two_view_initializer.h"

namespace marrt {

struct PipelineOptions {
  FramePreprocessorOptions preprocess;
  FeatureExtractorOptions features;
  FeatureMatcherOptions matcher;
  // Each track aligned against its birth patch after KLT (anchored_refiner.h).
  AnchoredRefinerOptions anchor;
  TwoViewInitializerOptions initializer;
  PnpOptions pnp;

  // Median feature displacement from the reference frame before initialisation is tried (DiEst).
  // A cheap gate: what refuses a degenerate pair is the initialiser's own parallax check
  // (TwoViewInitializerOptions::min_parallax_deg). Measured with marrt-bench tracking, 640x480,
  // 120 frames, against 12 px: orbit initialises at frame 3 instead of 4, forward at 13 instead
  // of 17, handheld at 7 either way (the 1 degree check holds it back); KITTI and Castle
  // unchanged. 6 px would make it frame 2 and 7 for orbit and forward, but orbit's ATE rises
  // (0.03 -> 0.05 %) and, with the map it builds, the covered-lens run of tracking_pipeline_test
  // finds only 15-17 PnP inliers when it relocalises (20 needed) and starts a new map instead.
  double min_init_parallax_px = 8.0;
  // Before a map exists: the reference frame is kept while enough of its features are still
  // tracked for a two-view problem with room for outliers: min_init_reference_tracks, or
  // min_init_track_ratio of those it started with if that is fewer (a scene with few corners),
  // never fewer than the initialiser's min_correspondences. Features leave the view fast in
  // forward motion and in turns: when fewer than min_init_track_ratio of the features the
  // reference started with are tracked, new corners are detected where the image emptied. Below
  // the bound the current frame becomes the reference; the tracks and the frames kept for the
  // revised poses carry on. Measured on the rendered drive (1241x376, 51 frames): with the
  // ratio alone (0.5, a new reference and no re-detection) the reference was renewed on frames
  // 1-6, the map initialised at frame 7 in a new world frame and frames 1-6 had no pose;
  // now it initialises at frame 1 and every frame has a pose.
  int min_init_reference_tracks = 100;
  double min_init_track_ratio = 0.5;
  // Before a map exists, a frame whose tracks a pure rotation from the reference explains is
  // reported ROTATION_ONLY: its orientation, its position held at the reference's (exact for a
  // camera that only turns; content drawn with it shows no parallax error). Its parallax (the
  // rotation-compensated displacements) also gates initialisation: the two-view initialiser is
  // not run while it cannot pass its own parallax check. A new reference taken during rotation
  // carries the orientation on. Off: such frames have no pose and DiEst alone gates.
  bool rotation_only_poses = true;
  PureRotationOptions rotation_only;
  // When a map initialises, the frames since its reference frame (at most this many) get their
  // poses in the new map by PnP on their stored tracks, reported once as revised poses
  // (FrameReport::revised_poses). 0: none.
  int max_backfill_frames = 60;
  // A new map point is triangulated once its two views see it under at least this angle.
  double min_triangulation_parallax_deg = 2.0;
  double max_triangulation_reprojection_px = 2.0;
  // A keyframe (new features) is made when fewer tracks than this fraction of max_features remain
  // with a map point, or fewer than `keyframe_capacity_ratio` of the tracks the image held after
  // the last detection (an image too small, or a scene too bare, to hold max_features corners at
  // the extractor's spacing), or when the camera has moved from the last keyframe by more than
  // `keyframe_baseline_ratio` of the scene's median depth (parallax enough for new points, and a
  // view relocalisation and joining cameras can recognise; 0: tracked ratio only). Measured with
  // marrt-bench tracking: at 0.2 it never fires before the tracked ratio on the rendered
  // sequences, KITTI or Castle (figures unchanged); at 0.1 it fires and the orbit's ATE rose from
  // 0.03 % to 0.09 % of the path, forward's from 0.02 % to 0.04 %. The capacity ratio decides at
  // 320x240 (~330 corners fit): 0.85 took the orbit from 106 keyframes in 120 frames to 41 (ATE
  // 0.31 -> 0.22 %, median 14.8 -> 4.5 ms a frame); 0.75 drifted on the loop (0.13 % against
  // 0.07 %), and 0.6 more (0.40 %). At 640x480 max_features decides, as before.
  double keyframe_tracked_ratio = 0.6;
  double keyframe_capacity_ratio = 0.85;
  double keyframe_baseline_ratio = 0.2;
  // Culling of the points keyframes describe, at every keyframe (map_point_culler.h).
  MapPointCullerOptions culling;
  // Keyframes the map keeps (the newest), and how a lost tracker finds its way back to them.
  // Loop closure can only recognise places the kept keyframes describe: 400 keep the rendered
  // loop's 300 frames (50-200 keyframes) and about 5 MB of descriptors and observations; 40,
  // the value before loop closure, kept about half a minute of walking.
  int max_keyframes = 400;
  RelocalizerOptions relocalizer;
  // The corners a frame is described by when it is relocalised (after a loss, into an archived
  // map, or joining another camera's): the tracker's detector with relocalization_features_factor
  // times its max_features, relocalization_min_distance_px apart. Denser than the tracker's own,
  // so that most corners the keyframes describe are among them.
  int relocalization_features_factor = 2;
  double relocalization_min_distance_px = 6.0;
  // The maps left at shot boundaries, and how a frame relocalises into one when its scene
  // returns (map_archive.h).
  MapArchiveOptions map_archive;
  // Local bundle adjustment over the newest keyframes, off the tracking thread.
  LocalBundleAdjusterOptions bundle_adjustment;
  // Loop closure (map/loop_closer.h), off the tracking thread: it can close loops over the
  // keyframes the map keeps (max_keyframes).
  LoopCloserOptions loop_closer;
  // SCal: the session's metric reference (none: the map keeps the first baseline as its unit),
  // tried on every frame with a pose until the frame shows it.
  std::optional<ScaleReference> scale_reference;
  ScaleCalibratorOptions scale;
  // A reference that waits for a view (a board, the ground) is judged once more on each of this
  // many later frames that show it, after it applied (looking at most 3x as many frames), and the
  // map is rescaled by the median: one frame's plane fit tilts a little, and a walking camera's
  // height bobs around the height given. 0: the first judgement stands.
  int scale_refine_frames = 30;
  // When the map's unit changes, the poses reported in its world frame are sent again in the new
  // unit (FrameReport::revised_poses): at most this many, the newest. 0: none.
  int max_reexpressed_poses = 2048;
  // Seed of every random choice (the thesis' Randomizer).
  uint64_t seed = 1;

  absl::Status Check() const;
};

}  // namespace marrt
