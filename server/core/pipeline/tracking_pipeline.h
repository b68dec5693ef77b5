// One session's monocular tracking pipeline (thesis chapter 4: Pre-processor → Tracker → Scene
// Understander), frame in, pose out. It composes the stages, each behind its own interface and
// timed per frame:
//   pyramid (the KLT pyramid on the Pre-processor's shared ICon/IGraC derivatives, stage igrac)
//   → feam (KLT, forward-backward and ZMCC checked)
//   → diest (DiEst: median feature displacement from the reference frame, while initialising)
//   → init (two-view E + triangulation, once DiEst sees parallax enough) or pnp (robust PnP + LM refinement,
//   the motion model's prediction tried first: motion_model.h)
//   → triangulate (new map points from tracks with enough parallax) → feex (new corners at keyframes)
//   → scal (SCal, while a metric reference waits: scale_calibrator.h); at keyframes, orb (the
//   ORB descriptors of the tracked map points, kept with the keyframe in the map: map/map.h) and
//   cull (map points the keyframes disagree with, or PnP kept rejecting, leave the map:
//   map/map_point_culler.h). After a loss every frame first tries reloc (map/relocalizer.h: ORB
//   matches against the newest keyframes + PnP;
//   state RELOCALIZED, map kept) and, while that fails, re-initialises a map chained to the last
//   pose (NEW_MAP). Every keyframe also collects the previous local bundle adjustment (ba: its
//   solve time on the adjuster's thread; ba_wait: the time this thread waited for it) and
//   submits the newest window (map/local_bundle_adjuster.h).
// Before them, the session's Pre-processor (frame_preprocessor.h) may deinterlace, equalise and
// drop the frame (blurred, no motion); a shot boundary archives the map (map/map_archive.h) and
// starts a new one in a fresh world frame (state NEW_MAP at its initialisation). While maps are
// archived, a frame first tries reloc_archive (at a shot boundary, on every frame without a map
// pose, on every `map_archive.every_frames`-th tracked frame): relocalising into an archived map; on success the
// session carries on in that map and its world frame (state RELOCALIZED, "relocalised into the map before the cut"),
// and the map it leaves is archived in turn. Every pose is in the world frame of the current map's first initialised
// reference camera (OCoST), with the first baseline of length 1 unless a metric reference says otherwise. Which of
// these a frame goes through is the tracker's phase (tracker_phase.h): one state, its transitions in one table.
//
// Not thread-safe: a session runs its pipeline on one worker thread.
#pragma once

#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "absl/status/statusor.h"
#include "server/core/camera/camera_intrinsics.h"
#include "server/core/camera/point_rectifier.h"
#include "server/core/camera/rolling_shutter.h"
#include "server/core/map/local_bundle_adjuster.h"
#include "server/core/map/loop_closer.h"
#include "server/core/map/map.h"
#include "server/core/map/map_archive.h"
#include "server/core/pipeline/motion_model.h"
#include "server/core/pipeline/pipeline_options.h"
#include "server/core/pipeline/pose_history.h"
#include "server/core/pipeline/scale_calibrator.h"
#include "server/core/pipeline/tracker_phase.h"
#include "server/core/pipeline/window_reviser.h"
#include "server/core/track/anchored_refiner.h"
#include "server/core/track/feature_extractor.h"
#include "server/core/track/feature_matcher.h"
#include "server/core/understand/pnp_estimator.h"
#include "server/core/understand/pure_rotation_estimator.h"
#include "server/core/understand/two_view_initializer.h"
#include "server/core/util/rigid3.h"
#include "server/core/util/sim3.h"
#include "server/core/util/timing.h"
#include "server/core/util/world_correction.h"

namespace marrt {

enum class TrackingState {
  kInitializing,
  kTracking,
  kLost,
  // Tracking came back after a loss by relocalisation against the map's keyframes (the map and
  // its world frame kept), or a frame relocalised into a map archived at a shot boundary (that
  // map and its world frame current again).
  kRelocalized,
  // A new map: after a loss, chained to the last known pose with the scale carried over from
  // the scene depth (approximate until relocalisation exists); after a shot boundary, a fresh
  // world frame.
  kNewMap,
  // The Pre-processor dropped the frame (see FrameReport::drop).
  kDropped,
  // No map yet, and a pure rotation from the reference frame explains the tracks: the pose is
  // the frame's orientation with the position held at the reference's (exact while the camera
  // only turns). No map points: anchors and depth wait for the map.
  kRotationOnly,
};

const char* TrackingStateName(TrackingState state);

struct TrackedFeature {
  cv::Point2f pixel;
  uint64_t point_id = 0;  // 0: no map point yet
};

// What the pipeline decided for one frame, and how long each stage took.
struct FrameReport {
  // This frame's number among the frames the pipeline was given since it was created (dropped
  // ones count); what revised poses refer to.
  uint64_t sequence = 0;
  TrackingState state = TrackingState::kInitializing;
  DropCause drop = DropCause::kNone;
  bool shot_boundary = false;
  std::string note;  // why initialisation waits or tracking was lost
  bool has_pose = false;
  Rigid3d world_from_cam;
  bool keyframe = false;
  // The map's unit is the metre (SCal has run on this map); `scale_note` says when it changed.
  bool scale_is_metric = false;
  std::string scale_note;
  int features = 0;  // features on this frame after detection
  int tracked = 0;   // features carried over from the previous frame
  int inliers = 0;
  int map_points = 0;
  int keyframes = 0;
  int culled_points = 0;  // map points culled on this frame (map_point_culler.h)
  // SCal rescaled the map on this frame: every length was multiplied by this (0: not rescaled).
  double map_rescaled_by = 0.0;
  StageTimings timings;
  std::vector<TrackedFeature> tracks;
  // Earlier frames posed anew on this frame (in the current world frame), oldest first: when a map
  // initialises, the frames since its reference (PnP on their stored tracks); when the map's unit
  // changes (map_rescaled_by, or a scale control between frames), every pose reported in the
  // world frame (at most max_reexpressed_poses), re-expressed in the new unit.
  std::vector<RevisedPose> revised_poses;
  // A loop was closed on this frame (map/loop_closer.h): the map, this pose and every pose
  // reported in the world frame (sent again in revised_poses) moved.
  bool loop_closed = false;
  std::string loop_note;  // what the loop closer found (or why not), when a search finished
  // The world moved under the map's keyframes on this frame (a loop closed, or the global
  // bundle adjustment after it applied), by keyframe: what was placed in the map while a
  // keyframe was current (anchors, poses) follows its correction. Empty: nothing moved.
  std::vector<WorldCorrection> world_moved;
};

class TrackingPipeline {
 public:
  static absl::StatusOr<std::unique_ptr<TrackingPipeline>> Create(const CameraIntrinsics& intrinsics,
                                                                  const PipelineOptions& options);

  // `gray` is an 8-bit image of the session's size (the caller validates it); `interlaced`
  // frames are deinterlaced first.
  FrameReport Process(const cv::Mat& gray, double timestamp_s, bool interlaced = false);

  // Drops the map and the archived ones; the next frame starts initialisation from scratch in a
  // fresh world frame.
  void Reset();

  // SCal (scale_calibrator.h): judges `reference` on the last frame with a pose and, when it
  // holds, rescales the map to metres. A reference that waits for a view (a board, the ground)
  // and is not yet satisfied stays pending and is tried on every later frame with a pose, and
  // again on every new map; it replaces the session's reference. A known distance is judged once.
  struct ScaleOutcome {
    absl::Status status;  // why it is not applied (yet); OK when applied
    bool applied = false;
    bool pending = false;  // kept, to be tried on later frames
    MetricScale scale;
  };
  ScaleOutcome SetScaleReference(const ScaleReference& reference);

  const CameraIntrinsics& intrinsics() const { return rectifier_.intrinsics(); }
  // Normalised undistorted coordinates of a pixel of the session's frames.
  Eigen::Vector2d PixelToNormalized(const cv::Point2f& pixel) const { return rectifier_.ToNormalized(pixel); }
  // World positions of the map points tracked in the last frame (the Register's hit tests).
  std::vector<Eigen::Vector3d> PointsInView() const;

  // Several cameras in one session (map/shared_map.h). The current map as another camera can
  // join it (Map::Described(): its keyframes with their descriptors and the points they
  // describe); null before the first keyframe.
  std::shared_ptr<const Map> SnapshotMap() const;
  // The current map (outputs.map reads it after each frame).
  const Map& map() const { return map_; }
  // Join `map` (another camera's snapshot; a newer one replaces the older): until a frame
  // relocalises into it, no map of this camera's own is started (state INITIALIZING, the note
  // says it waits); then every pose is in that map's world frame (state RELOCALIZED once).
  void JoinSharedMap(const Map& map);
  // A camera that joins a session: no map of its own is started while it waits for the first
  // snapshot (JoinSharedMap) and for a view the snapshot knows (phase kJoining).
  void ExpectSharedMap() { Apply(TrackerEvent::kJoin); }
  bool joining() const { return phase_ == TrackerPhase::kJoining; }
  TrackerPhase phase() const { return phase_; }

 private:
  // Pixels of the frame being processed -> normalised coordinates: lens distortion removed and,
  // while tracking, the rolling shutter (shutter_; `depths`, when known, one per pixel).
  void NormalizeThisFrame(const std::vector<cv::Point2f>& pixels, std::vector<Eigen::Vector2d>* xy,
                          const std::vector<double>* depths = nullptr) const;
  Eigen::Vector2d NormalizeThisFrame(const cv::Point2f& pixel) const;
  // PnP on this frame's `pixels` of map `points`, each pixel's rolling shutter undone at the
  // depth `predicted` gives it.
  PnpResult EstimateShutteredPose(const std::vector<Eigen::Vector3d>& points, const std::vector<cv::Point2f>& pixels,
                                  const Rigid3d& predicted) const;

  struct Track {
    cv::Point2f pixel;             // in the current frame
    cv::Point2f ref_pixel;         // in the initialisation reference frame (in_reference)
    bool in_reference = true;      // seen in the reference frame: a two-view correspondence
    Eigen::Vector2d birth_xy;      // normalised, in the frame the track was born in
    Rigid3d birth_cam_from_world;  // that frame's pose, once known
    bool birth_posed = false;
    uint64_t birth_keyframe = 0;  // the keyframe it was born in (0: none), whose pose BA may move
    uint64_t point_id = 0;
    uint64_t track_id = 0;  // unique in the pipeline's life
    // The patch the track is aligned against after KLT, and where it lies now (null: anchored on
    // the next frame, from this one, unless its patch was refused for its texture: KLT alone
    // follows it then; a patch cut by the image's border is tried again on each frame).
    std::shared_ptr<const TrackAnchor> anchor;
    AnchorWarp anchor_warp;
    bool anchor_refused = false;
  };

  // The tracks' reference and current positions, pixels and normalised (initialisation's input).
  struct InitCorrespondences {
    std::vector<size_t> track;  // the track each correspondence is
    std::vector<cv::Point2f> ref_px, cur_px;
    std::vector<Eigen::Vector2d> ref_xy, cur_xy;
  };
  // Whether a pure rotation from the reference explains the tracks (ROTATION_ONLY).
  struct RotationCheck {
    std::optional<Rigid3d> cam_from_world;  // this frame's, the position held at the reference's
    int inliers = 0;
    double parallax_px = 0.0;  // rotation-compensated, as the initialiser judges parallax
    std::string reason;        // why not, when it was tried
  };

  TrackingPipeline(const CameraIntrinsics& intrinsics, const PipelineOptions& options, FramePreprocessor preprocessor);

  // The one place the phase changes (tracker_phase.h).
  void Apply(TrackerEvent event);
  // Drops the current map (not the archived ones); the next map begins as `origin` says.
  void ResetMap(MapOrigin origin);
  void TrackFeatures(const ImagePyramid& pyramid, FrameReport* report);
  void StartReference(const cv::Mat& gray, FrameReport* report);
  // kInitializing, one frame: the rotation check, the parallax gates, then two-view
  // initialisation and the new map.
  void TryInitialize(const cv::Mat& gray, FrameReport* report);
  InitCorrespondences CollectInitCorrespondences() const;
  RotationCheck CheckRotation(const InitCorrespondences& c, FrameReport* report) const;
  // While enough of the reference's tracks survive for a two-view problem it is kept, and corners
  // are detected afresh into the image's emptied parts (tracks for the next reference). Below
  // that, this frame becomes the reference (true): the tracks and the window carry on.
  bool RenewReferenceIfThin(const RotationCheck& rotation, const cv::Mat& gray, FrameReport* report);
  // DiEst and the rotation-compensated parallax: true when the initialiser is worth running;
  // otherwise the note says what it waits for.
  bool ParallaxGate(const InitCorrespondences& c, const RotationCheck& rotation, const std::string& rotation_note,
                    FrameReport* report) const;
  // The two-view result becomes the new map (its points, the tracks' births, the first keyframes).
  void CreateMap(const TwoViewResult& two_view, const InitCorrespondences& c, const cv::Mat& gray, FrameReport* report);
  // While initialising, a frame a pure rotation explains is reported ROTATION_ONLY.
  void ReportRotation(const RotationCheck& rotation, FrameReport* report);
  // ROTATION_ONLY poses are reported: before the first map of a world frame (not after a loss),
  // while the reference frame's orientation is known.
  bool RotationOnlyAllowed() const;
  // Keeps this frame's tracks for the revised poses (at most max_backfill_frames frames).
  void RecordWindowFrame(uint64_t sequence);
  // The map just initialised: the window's frames posed in it (PnP on their stored tracks), and
  // the tracks born since the reference given their oldest posed view as their birth.
  void ReviseWindowPoses(FrameReport* report);
  // When the frame that founded the world frame (world_origin_sequence_) was revised but is not
  // the reference the map was made from, the map is re-expressed so that it is the origin again:
  // one world frame across reference changes. True when done.
  bool ReanchorAtWorldOrigin(FrameReport* report);
  void TrackPose(const cv::Mat& gray, FrameReport* report);
  void TriangulateNewPoints(FrameReport* report);
  // New features; `birth_keyframe` is the keyframe this frame just became (0: none).
  void AddFeatures(const cv::Mat& gray, bool posed, FrameReport* report, uint64_t birth_keyframe = 0);
  void FillCounts(FrameReport* report) const;
  // The map's side of a keyframe: the ORB descriptors of the map points tracked in this frame.
  void AddKeyframe(const cv::Mat& gray, FrameReport* report);
  // While lost: matches the frame against the keyframes; true (and tracking resumes) on success.
  bool TryRelocalize(const cv::Mat& gray, FrameReport* report);
  // Tracking resumes at a relocalised frame: its PnP inliers become the tracks (with their map
  // points), plus fresh corners; the initialisation under way, if any, is dropped.
  void ResumeAt(const Relocalization& found, const cv::Mat& gray, FrameReport* report);
  // When due (at a shot boundary, on frames without a map pose, every map_archive.every_frames-th
  // tracked frame): matches the frame against the archived maps; true when it relocalised into
  // one, which is then the current map.
  bool TryArchivedMaps(const cv::Mat& gray, bool shot_boundary, FrameReport* report);
  // Moves the current map (Map::Described()) into the archive; the pipeline is left without
  // keyframes, points or tracks.
  void ArchiveCurrentMap();
  // Local BA: applies the finished window's result (waiting for it), then submits the newest window.
  void AdjustLocalBundle(FrameReport* report);
  // Waits for the window being adjusted and applies its result to the map and the keyframes.
  void CollectLocalBundle(FrameReport* report);
  // Applies a usable local adjustment to the map, the tracks and the pose.
  void ApplyAdjustment(const BundleResult& done);
  // Applies the global adjustment after a loop: what was made since its snapshot moves with the
  // snapshot's newest keyframe, every other point with the keyframe that placed it, and the
  // poses reported follow their keyframes.
  void ApplyGlobalAdjustment(const BundleResult& done, FrameReport* report);
  // After an adjustment is applied: the keyframes, tracked points and poses tracking made from the
  // window's newest keyframe since the window was taken move with that keyframe
  // (NewestKeyframeCorrection), so the map stays consistent with the tracks.
  void FollowNewestKeyframe(const Rigid3d& new_from_old_world, const BundleResult& result);
  // Loop closure: applies the loop closer's result loop_closer.apply_after_frames frames after
  // its job was submitted (waiting for it), and at a keyframe with no job running submits the map.
  void CloseLoops(FrameReport* report, bool at_keyframe);
  // The map changed under the loop closer's job (its result is dropped); a new map also drops
  // the places it indexed.
  void DropLoopJob(bool forget_places);
  // The world moved under the keyframes (`world_moved`, by keyframe, oldest first): every pose
  // reported in it is re-expressed (sent again in the next report's revised_poses) and the
  // report says so, for what else follows the map (anchors).
  void MoveReportedWorld(std::vector<WorldCorrection> world_moved, FrameReport* report);
  // Moves the live map, the tracks, the pose and the poses reported to where the closure put
  // them; what tracking added since the closer's snapshot moves with its newest keyframe.
  void ApplyLoopClosure(const LoopClosure& closure, FrameReport* report);
  // At a keyframe: removes the points the keyframes disagree with (map/map_point_culler.h).
  void CullPoints(FrameReport* report);
  // Judges the pending reference on this frame (it has a pose) and applies it when it holds.
  void TryPendingScale(const cv::Mat& gray, FrameReport* report);
  absl::StatusOr<MetricScale> JudgeScale(const ScaleReference& reference, const cv::Mat& gray) const;
  // Multiplies every length of the map (points, poses, the poses reported so far) by
  // `metres_per_unit`; `report` (this frame's, or null between frames) says so (map_rescaled_by,
  // its pose in the new unit) and gets its revised poses re-expressed, and the next report every
  // pose reported in the world frame.
  void RescaleMap(double metres_per_unit, FrameReport* report);
  // The report's poses are recorded; after a rescale, every earlier one is sent again.
  void RecordPoses(FrameReport* report);
  // After a reference that waits for a view applied: judged again on later frames, the map is
  // rescaled once more by the median of those judgements (PipelineOptions::scale_refine_frames).
  void StartScaleRefinement(const ScaleReference& reference);
  void RefineScale(const cv::Mat& gray, FrameReport* report);
  void EraseTrack(size_t index);

  PipelineOptions options_;
  FramePreprocessor preprocessor_;
  PointRectifier rectifier_;
  // This frame's rolling-shutter correction (rolling_shutter.h), from the motion model while
  // tracking; inactive otherwise, and for a global-shutter camera.
  ShutterCorrection shutter_;
  double focal_px_;
  FeatureExtractor extractor_;
  FeatureExtractor reloc_extractor_;
  FeatureMatcher matcher_;
  AnchoredRefiner refiner_;
  TwoViewInitializer initializer_;
  PnpEstimator pnp_;
  MotionModel motion_;        // the next frame's predicted pose, PnP's first guess
  double timestamp_s_ = 0.0;  // the frame being processed
  PureRotationEstimator rotation_;

  TrackerPhase phase_ = TrackerPhase::kNoReference;
  MapOrigin origin_ = MapOrigin::kFirst;
  int reference_features_ = 0;
  Rigid3d ref_from_world_;  // pose of the reference frame when re-initialising after a loss
  double last_median_depth_ = 0.0;
  Rigid3d cam_from_world_;  // pose of the last frame with a pose
  ImagePyramid prev_pyramid_;
  FrameDerivatives frame_derivatives_;  // the current frame's (Pre-processor, stage igrac)
  std::vector<Track> tracks_;
  // The tracks the last detection left, in [max_features / 4, max_features]: what this camera's
  // images hold at the extractor's spacing, which a small image or a bare scene keeps below
  // max_features (the keyframe rule's keyframe_capacity_ratio is of this). The floor keeps one
  // blank frame from stopping keyframes.
  int feature_capacity_ = 0;
  Map map_;
  MapArchive archive_;
  int frames_since_archive_try_ = 0;
  std::string archive_reason_;                            // why the last try against the archived maps found none
  std::unique_ptr<LocalBundleAdjuster> bundle_adjuster_;  // null when disabled
  std::unique_ptr<LoopCloser> loop_closer_;               // null when disabled
  std::optional<uint64_t> loop_submitted_at_;             // the frame its running job was submitted at
  std::unique_ptr<LocalBundleAdjuster> global_adjuster_;  // the whole map after a loop; null when disabled
  std::optional<uint64_t> global_ba_submitted_at_;
  uint64_t next_track_id_ = 1;
  uint64_t sequence_ = 0;           // the next frame's FrameReport::sequence
  std::deque<WindowFrame> window_;  // the frames since the initialisation reference (window_reviser.h)
  // The reference frame's pose in the world frame is known (ref_from_world_), and whether any
  // pose has been reported in the current world frame.
  bool reference_posed_ = true;
  bool world_posed_ = false;
  // The frame that founded the current world frame (its first reference), and the current reference.
  uint64_t world_origin_sequence_ = 0;
  uint64_t reference_sequence_ = 0;
  // Where the map was to begin before a renewal broke the orientation chain (origin_ became
  // kNewWorld): restored when the map is re-anchored at the world's origin after all.
  std::optional<MapOrigin> origin_before_break_;

  // SCal state: the reference waiting for a view, the one re-armed for every new map, and the
  // last frame with a pose (what a control's known distance refers to).
  std::optional<ScaleReference> pending_scale_, standing_scale_;
  cv::Mat last_posed_gray_;
  // The reference being refined after it applied, the judgements so far (metres per current
  // unit) and the frames looked at.
  std::optional<ScaleReference> refining_scale_;
  std::vector<double> refine_estimates_;
  int refine_frames_seen_ = 0;
  // The poses reported in the world frame, and whether the unit changed since the last report.
  PoseHistory reported_poses_;
  bool reexpress_poses_ = false;
};

}  // namespace marrt
