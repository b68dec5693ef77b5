#include "server/core/pipeline/tracking_pipeline.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <unordered_set>

#include "absl/strings/str_cat.h"
#include "server/core/map/map_point_culler.h"
#include "server/core/map/relocalizer.h"
#include "server/core/preprocess/disparity_estimator.h"
#include "server/core/track/orb_describer.h"
#include "server/core/understand/triangulation.h"
#include "server/core/util/field_error.h"
#include "server/core/util/median.h"
#include "server/core/util/status_macros.h"

namespace marrt {
namespace {

// Angle between the viewing rays of two observations, degrees: a cheap bound on the parallax a
// triangulation would get, used to skip hopeless candidates.
double RayAngleDeg(const Rigid3d& cam1_from_world, const Eigen::Vector2d& xy1, const Rigid3d& cam2_from_world,
                   const Eigen::Vector2d& xy2) {
  const Eigen::Vector3d r1 = cam1_from_world.rotation.conjugate() * xy1.homogeneous();
  const Eigen::Vector3d r2 = cam2_from_world.rotation.conjugate() * xy2.homogeneous();
  const double c = std::clamp(r1.normalized().dot(r2.normalized()), -1.0, 1.0);
  return std::acos(c) * 180.0 / M_PI;
}

}  // namespace

const char* TrackingStateName(TrackingState state) {
  switch (state) {
    case TrackingState::kInitializing: return "INITIALIZING";
    case TrackingState::kTracking: return "TRACKING";
    case TrackingState::kLost: return "LOST";
    case TrackingState::kNewMap: return "NEW_MAP";
    case TrackingState::kRelocalized: return "RELOCALIZED";
    case TrackingState::kDropped: return "DROPPED";
    case TrackingState::kRotationOnly: return "ROTATION_ONLY";
  }
  return "UNKNOWN";
}

absl::StatusOr<std::unique_ptr<TrackingPipeline>> TrackingPipeline::Create(const CameraIntrinsics& intrinsics,
                                                                           const PipelineOptions& options) {
  MARRT_RETURN_IF_ERROR(intrinsics.Check());
  MARRT_RETURN_IF_ERROR(options.Check());
  if (options.scale_reference) {
    MARRT_RETURN_IF_ERROR(
        PrefixField(options.scale_reference->Check(intrinsics.width, intrinsics.height), "scale_reference"));
  }
  MARRT_ASSIGN_OR_RETURN(FramePreprocessor preprocessor, FramePreprocessor::Create(options.preprocess, intrinsics));
  // The tracker sees the pre-processed frames' camera: pinhole when they were undistorted whole.
  const CameraIntrinsics tracking_camera = preprocessor.output_camera();
  return std::unique_ptr<TrackingPipeline>(new TrackingPipeline(tracking_camera, options, std::move(preprocessor)));
}

TrackingPipeline::TrackingPipeline(const CameraIntrinsics& intrinsics, const PipelineOptions& options,
                                   FramePreprocessor preprocessor)
    : options_(options),
      preprocessor_(std::move(preprocessor)),
      rectifier_(intrinsics),
      focal_px_(0.5 * (intrinsics.fx + intrinsics.fy)),
      extractor_(options.features),
      reloc_extractor_([&] {
        FeatureExtractorOptions o = options.features;
        o.max_features *= options.relocalization_features_factor;
        o.min_distance_px = options.relocalization_min_distance_px;
        return o;
      }()),
      matcher_(options.matcher),
      refiner_(options.anchor),
      initializer_([&] {
        TwoViewInitializerOptions o = options.initializer;
        o.robust.seed = options.seed;
        return o;
      }()),
      pnp_([&] {
        PnpOptions o = options.pnp;
        o.robust.seed = options.seed;
        return o;
      }()),
      rotation_([&] {
        PureRotationOptions o = options.rotation_only;
        o.robust.seed = options.seed;
        return o;
      }()),
      map_(options.max_keyframes),
      archive_(options.map_archive),
      bundle_adjuster_(options.bundle_adjustment.enabled
                           ? std::make_unique<LocalBundleAdjuster>(options.bundle_adjustment)
                           : nullptr),
      loop_closer_(options.loop_closer.enabled ? std::make_unique<LoopCloser>(options.loop_closer) : nullptr),
      global_adjuster_(options.loop_closer.enabled && options.loop_closer.global_bundle_adjustment.enabled
                           ? std::make_unique<LocalBundleAdjuster>(options.loop_closer.global_bundle_adjustment)
                           : nullptr),
      pending_scale_(options.scale_reference),
      standing_scale_(options.scale_reference),
      reported_poses_(options.max_reexpressed_poses) {}

std::vector<Eigen::Vector3d> TrackingPipeline::PointsInView() const {
  std::vector<Eigen::Vector3d> points;
  for (const Track& track : tracks_) {
    if (track.point_id != 0 && map_.HasPoint(track.point_id)) points.push_back(map_.Point(track.point_id));
  }
  return points;
}

void TrackingPipeline::Apply(TrackerEvent event) { phase_ = NextPhase(phase_, event); }

void TrackingPipeline::Reset() {
  preprocessor_.Reset();
  archive_.Clear();
  frames_since_archive_try_ = 0;
  Apply(TrackerEvent::kReset);
  ResetMap(MapOrigin::kFirst);
}

void TrackingPipeline::ResetMap(MapOrigin origin) {
  origin_ = origin;
  ref_from_world_ = Rigid3d();
  cam_from_world_ = Rigid3d();
  last_median_depth_ = 0.0;
  prev_pyramid_ = ImagePyramid();
  tracks_.clear();
  if (bundle_adjuster_) bundle_adjuster_->Cancel();
  DropLoopJob(/*forget_places=*/true);
  // A new map has a new unit: metric again only when its reference holds on it.
  map_.Clear();
  window_.clear();
  reference_posed_ = true;
  world_posed_ = false;
  pending_scale_ = standing_scale_;
  refining_scale_.reset();
  last_posed_gray_ = cv::Mat();
  origin_before_break_.reset();
  reported_poses_.Clear();  // a new world frame
  reexpress_poses_ = false;
}

void TrackingPipeline::NormalizeThisFrame(const std::vector<cv::Point2f>& pixels, std::vector<Eigen::Vector2d>* xy,
                                          const std::vector<double>* depths) const {
  rectifier_.ToNormalized(pixels, xy);
  shutter_.ToMiddleRow(pixels, xy, depths);
}

Eigen::Vector2d TrackingPipeline::NormalizeThisFrame(const cv::Point2f& pixel) const {
  return shutter_.ToMiddleRow(rectifier_.ToNormalized(pixel), pixel.y);
}

FrameReport TrackingPipeline::Process(const cv::Mat& input, double timestamp_s, bool interlaced) {
  timestamp_s_ = timestamp_s;
  shutter_ = ShutterCorrection();
  FrameReport report;
  report.sequence = sequence_++;
  absl::StatusOr<PreprocessedFrame> pre = preprocessor_.Process(input, interlaced, &report.timings);
  if (!pre.ok()) {
    // The service validated the frame; a failure here is a bug, reported as a lost frame.
    report.state = TrackingState::kLost;
    report.note = absl::StrCat("pre-processing failed: ", pre.status().message());
    FillCounts(&report);
    return report;
  }
  if (pre->drop != DropCause::kNone) {
    report.state = TrackingState::kDropped;
    report.drop = pre->drop;
    report.note = pre->note;
    FillCounts(&report);
    return report;
  }
  if (pre->shot_boundary) {
    report.shot_boundary = true;
    ArchiveCurrentMap();
    Apply(TrackerEvent::kShotBoundary);
    ResetMap(MapOrigin::kNewWorld);
  }
  const cv::Mat& gray = pre->gray;
  frame_derivatives_ = std::move(pre->derivatives);  // this frame's, shared by the pyramid and FeEx
  ImagePyramid pyramid;
  {
    ScopedStageTimer t(&report.timings, "pyramid");
    pyramid = matcher_.BuildPyramid(frame_derivatives_);
  }
  if (!prev_pyramid_.empty()) TrackFeatures(pyramid, &report);
  prev_pyramid_ = std::move(pyramid);

  if (TryArchivedMaps(gray, report.shot_boundary, &report)) {
    // Back in a map from before a cut, or joined another camera's.
  } else {
    switch (phase_) {
      case TrackerPhase::kJoining:
        report.state = TrackingState::kInitializing;
        report.note = absl::StrCat("joining the session's map: waiting for a view it knows (", archive_reason_, ")");
        break;
      case TrackerPhase::kNoReference:
      case TrackerPhase::kInitializing:
        if (origin_ == MapOrigin::kAfterLoss && TryRelocalize(gray, &report)) break;  // back in the map
        if (phase_ == TrackerPhase::kNoReference) {
          StartReference(gray, &report);
        } else {
          TryInitialize(gray, &report);
        }
        break;
      case TrackerPhase::kTracking: TrackPose(gray, &report); break;
    }
  }
  if (loop_closer_ && !report.keyframe && report.has_pose && phase_ == TrackerPhase::kTracking) {
    CloseLoops(&report, /*at_keyframe=*/false);
  }
  if (report.has_pose) world_posed_ = true;
  if (report.has_pose && phase_ == TrackerPhase::kTracking) {
    last_posed_gray_ = gray;
    if (pending_scale_) {
      TryPendingScale(gray, &report);
    } else if (refining_scale_) {
      RefineScale(gray, &report);
    }
  }
  report.scale_is_metric = map_.scale_is_metric();
  RecordPoses(&report);
  FillCounts(&report);
  return report;
}

void TrackingPipeline::RecordPoses(FrameReport* report) {
  for (const RevisedPose& revised : report->revised_poses) {
    reported_poses_.Record(revised.sequence, revised.world_from_cam);
  }
  if (report->has_pose) reported_poses_.Record(report->sequence, report->world_from_cam);
  if (!reexpress_poses_) return;
  reexpress_poses_ = false;
  // Every earlier pose of the world frame, in the new unit; those revised on this frame already are.
  std::vector<RevisedPose> revised;
  revised.reserve(reported_poses_.poses().size());
  for (const RevisedPose& pose : reported_poses_.poses()) {
    if (pose.sequence < report->sequence) revised.push_back(pose);
  }
  report->revised_poses = std::move(revised);
}

absl::StatusOr<MetricScale> TrackingPipeline::JudgeScale(const ScaleReference& reference, const cv::Mat& gray) const {
  ScaleFrame frame;
  frame.gray = gray;
  frame.rectifier = &rectifier_;
  frame.cam_from_world = cam_from_world_;
  for (const Track& tr : tracks_) {
    if (tr.point_id == 0) continue;
    frame.pixels.emplace_back(tr.pixel.x, tr.pixel.y);
    frame.points_world.push_back(map_.Point(tr.point_id));
  }
  return EstimateMetricScale(reference, frame, options_.scale);
}

void TrackingPipeline::TryPendingScale(const cv::Mat& gray, FrameReport* report) {
  ScopedStageTimer t(&report->timings, "scal");
  const absl::StatusOr<MetricScale> scale = JudgeScale(*pending_scale_, gray);
  if (!scale.ok()) {
    report->scale_note = absl::StrCat("metric scale (", pending_scale_->Name(), ") waits: ", scale.status().message());
    return;
  }
  RescaleMap(scale->metres_per_unit, report);
  report->scale_note =
      absl::StrCat("metric scale from the ", scale->description, ": 1 map unit was ", scale->metres_per_unit, " m");
  StartScaleRefinement(*pending_scale_);
  pending_scale_.reset();
}

void TrackingPipeline::StartScaleRefinement(const ScaleReference& reference) {
  refining_scale_.reset();
  refine_estimates_.clear();
  refine_frames_seen_ = 0;
  if (reference.WaitsForView() && options_.scale_refine_frames > 0) refining_scale_ = reference;
}

void TrackingPipeline::RefineScale(const cv::Mat& gray, FrameReport* report) {
  ScopedStageTimer t(&report->timings, "scal");
  ++refine_frames_seen_;
  if (const absl::StatusOr<MetricScale> scale = JudgeScale(*refining_scale_, gray); scale.ok()) {
    refine_estimates_.push_back(scale->metres_per_unit);
  }
  const int wanted = options_.scale_refine_frames;
  if (static_cast<int>(refine_estimates_.size()) < wanted && refine_frames_seen_ < 3 * wanted) return;
  const std::string name = refining_scale_->Name();
  refining_scale_.reset();
  if (refine_estimates_.empty()) return;  // the first judgement stands
  const double s = Median(refine_estimates_);
  RescaleMap(s, report);
  report->scale_note =
      absl::StrCat("metric scale refined: the median of ", refine_estimates_.size(), " more judgements of the ", name,
                   " over ", refine_frames_seen_, " frames; lengths times ", s);
}

TrackingPipeline::ScaleOutcome TrackingPipeline::SetScaleReference(const ScaleReference& reference) {
  ScaleOutcome outcome;
  if (reference.WaitsForView()) standing_scale_ = reference;
  pending_scale_.reset();
  refining_scale_.reset();
  if (absl::Status s = reference.Check(rectifier_.intrinsics().width, rectifier_.intrinsics().height); !s.ok()) {
    outcome.status = s;
    return outcome;
  }
  if (phase_ != TrackerPhase::kTracking || last_posed_gray_.empty()) {
    outcome.status = absl::FailedPreconditionError("there is no map yet: the last frame has no pose");
  } else {
    absl::StatusOr<MetricScale> scale = JudgeScale(reference, last_posed_gray_);
    if (scale.ok()) {
      RescaleMap(scale->metres_per_unit, /*report=*/nullptr);
      StartScaleRefinement(reference);
      outcome.applied = true;
      outcome.scale = *scale;
      return outcome;
    }
    outcome.status = scale.status();
  }
  if (reference.WaitsForView() && outcome.status.code() == absl::StatusCode::kFailedPrecondition) {
    pending_scale_ = reference;
    outcome.pending = true;
  }
  return outcome;
}

void TrackingPipeline::RescaleMap(double metres_per_unit, FrameReport* report) {
  if (bundle_adjuster_) bundle_adjuster_->Cancel();  // its window is in the old unit
  DropLoopJob(/*forget_places=*/false);              // so is its snapshot
  const double s = metres_per_unit;
  map_.Rescale(s);
  cam_from_world_.translation *= s;
  ref_from_world_.translation *= s;
  for (Track& tr : tracks_) tr.birth_cam_from_world.translation *= s;
  last_median_depth_ *= s;
  for (double& e : refine_estimates_) e /= s;  // metres per unit, the unit now s times longer
  reported_poses_.Rescale(s);
  if (report != nullptr) {
    report->map_rescaled_by = s;
    report->world_from_cam = cam_from_world_.Inverse();
    for (RevisedPose& revised : report->revised_poses) revised.world_from_cam.translation *= s;
  }
  reexpress_poses_ = true;
}

void TrackingPipeline::TrackFeatures(const ImagePyramid& pyramid, FrameReport* report) {
  std::vector<cv::Point2f> prev(tracks_.size()), cur;
  {
    ScopedStageTimer t(&report->timings, "feam");
    for (size_t i = 0; i < tracks_.size(); ++i) prev[i] = tracks_[i].pixel;
    std::vector<unsigned char> ok;
    matcher_.Track(prev_pyramid_, pyramid, prev, &cur, &ok);
    size_t kept = 0;
    for (size_t i = 0; i < tracks_.size(); ++i) {
      if (!ok[i]) {
        if (tracks_[i].point_id != 0) map_.ReleasePoint(tracks_[i].point_id);
        continue;
      }
      tracks_[kept] = tracks_[i];
      tracks_[kept].pixel = cur[i];
      prev[kept] = prev[i];
      ++kept;
    }
    tracks_.resize(kept);
    report->tracked = static_cast<int>(kept);
  }
  if (!refiner_.options().enabled) return;
  ScopedStageTimer t(&report->timings, "anchor");
  for (size_t i = 0; i < tracks_.size(); ++i) {
    Track& tr = tracks_[i];
    if (tr.anchor_refused) continue;
    if (tr.anchor == nullptr) {  // born (or anchored afresh) on the previous frame
      bool outside = false;
      tr.anchor = refiner_.MakeAnchor(prev_pyramid_.levels[0], prev[i], &outside);
      tr.anchor_warp = AnchorWarp();
      // A patch cut by the border is tried again on the next frame; a poorly textured one never.
      tr.anchor_refused = tr.anchor == nullptr && !outside;
      if (tr.anchor == nullptr) continue;
    }
    if (refiner_.Refine(pyramid.levels[0], *tr.anchor, &tr.anchor_warp, &tr.pixel) == RefineOutcome::kAnchorLost) {
      tr.anchor = nullptr;  // anchored afresh on the next frame
    }
  }
}

void TrackingPipeline::StartReference(const cv::Mat& gray, FrameReport* report) {
  for (const Track& tr : tracks_) {
    if (tr.point_id != 0) map_.ReleasePoint(tr.point_id);
  }
  tracks_.clear();
  AddFeatures(gray, /*posed=*/false, report);
  for (Track& tr : tracks_) tr.ref_pixel = tr.pixel;
  reference_features_ = static_cast<int>(tracks_.size());
  const bool taken = reference_features_ >= options_.initializer.min_correspondences;
  Apply(taken ? TrackerEvent::kReferenceTaken : TrackerEvent::kReferenceRefused);
  window_.clear();
  if (taken) RecordWindowFrame(report->sequence);
  const bool after_loss = origin_ == MapOrigin::kAfterLoss;
  report->state = after_loss ? TrackingState::kLost : TrackingState::kInitializing;
  report->note = taken ? "reference frame taken; waiting for parallax"
                       : absl::StrCat("only ", reference_features_, " features on the reference frame");
  reference_sequence_ = report->sequence;
  // The first reference of a world frame is that frame's origin: its pose is known.
  if (!world_posed_ && !after_loss) {
    reference_posed_ = true;
    world_origin_sequence_ = report->sequence;
  }
  if (taken && RotationOnlyAllowed()) {
    report->state = TrackingState::kRotationOnly;
    report->has_pose = true;
    report->world_from_cam = ref_from_world_.Inverse();
    cam_from_world_ = ref_from_world_;
  }
}

bool TrackingPipeline::RotationOnlyAllowed() const {
  return options_.rotation_only_poses && origin_ != MapOrigin::kAfterLoss && reference_posed_;
}

void TrackingPipeline::RecordWindowFrame(uint64_t sequence) {
  if (options_.max_backfill_frames == 0) return;
  WindowFrame frame;
  frame.sequence = sequence;
  frame.pixels.reserve(tracks_.size());
  for (const Track& tr : tracks_) frame.pixels.emplace_back(tr.track_id, tr.pixel);
  window_.push_back(std::move(frame));
  while (static_cast<int>(window_.size()) > options_.max_backfill_frames) window_.pop_front();
}

void TrackingPipeline::ReviseWindowPoses(FrameReport* report) {
  ScopedStageTimer t(&report->timings, "revise");
  std::unordered_map<uint64_t, Eigen::Vector3d> points_of_tracks;
  WindowFrame live;
  live.sequence = report->sequence;
  for (const Track& tr : tracks_) {
    if (tr.point_id != 0) points_of_tracks.emplace(tr.track_id, map_.Point(tr.point_id));
    live.pixels.emplace_back(tr.track_id, tr.pixel);
  }
  std::erase_if(window_, [&](const WindowFrame& f) { return f.sequence == report->sequence; });  // the live one
  WindowReviserInputs in;
  in.frames = &window_;
  in.live = &live;
  in.live_cam_from_world = cam_from_world_;
  in.points_of_tracks = &points_of_tracks;
  in.rectifier = &rectifier_;
  in.pnp = &pnp_;
  in.triangulation.min_parallax_deg = options_.min_triangulation_parallax_deg;
  in.triangulation.max_reprojection_norm = options_.max_triangulation_reprojection_px / focal_px_;
  const std::vector<WindowRevision> revised = ReviseWindow(in);
  // Tracks born after the reference, without a point: their oldest posed view becomes their birth.
  std::unordered_map<uint64_t, size_t> unborn;
  for (size_t i = 0; i < tracks_.size(); ++i) {
    if (!tracks_[i].in_reference && tracks_[i].point_id == 0) unborn.emplace(tracks_[i].track_id, i);
  }
  size_t next = 0;
  for (const WindowFrame& frame : window_) {
    if (next == revised.size()) break;
    if (revised[next].sequence != frame.sequence) continue;
    const Rigid3d& cam_from_world = revised[next++].cam_from_world;
    report->revised_poses.push_back({frame.sequence, cam_from_world.Inverse()});
    for (const auto& [track_id, pixel] : frame.pixels) {
      const auto it = unborn.find(track_id);
      if (it == unborn.end()) continue;
      Track& tr = tracks_[it->second];
      tr.birth_xy = rectifier_.ToNormalized(pixel);
      tr.birth_cam_from_world = cam_from_world;
      unborn.erase(it);
    }
  }
  window_.clear();
}

bool TrackingPipeline::ReanchorAtWorldOrigin(FrameReport* report) {
  if (origin_ == MapOrigin::kAfterLoss || world_origin_sequence_ == reference_sequence_) return false;
  const auto origin = std::find_if(report->revised_poses.begin(), report->revised_poses.end(),
                                   [&](const RevisedPose& r) { return r.sequence == world_origin_sequence_; });
  if (origin == report->revised_poses.end()) return false;
  // The origin frame was posed at the world's origin: the world frame is its camera frame.
  const Rigid3d new_from_old = origin->world_from_cam.Inverse();
  const Rigid3d old_from_new = origin->world_from_cam;
  DropLoopJob(/*forget_places=*/false);  // its snapshot is in the old world frame
  map_.Transform(new_from_old);
  cam_from_world_ = cam_from_world_ * old_from_new;
  ref_from_world_ = ref_from_world_ * old_from_new;
  for (Track& tr : tracks_) tr.birth_cam_from_world = tr.birth_cam_from_world * old_from_new;
  for (RevisedPose& r : report->revised_poses) r.world_from_cam = new_from_old * r.world_from_cam;
  reference_posed_ = true;
  return true;
}

TrackingPipeline::InitCorrespondences TrackingPipeline::CollectInitCorrespondences() const {
  InitCorrespondences c;
  for (size_t i = 0; i < tracks_.size(); ++i) {
    if (!tracks_[i].in_reference) continue;
    c.track.push_back(i);
    c.ref_px.push_back(tracks_[i].ref_pixel);
    c.cur_px.push_back(tracks_[i].pixel);
  }
  rectifier_.ToNormalized(c.ref_px, &c.ref_xy);
  rectifier_.ToNormalized(c.cur_px, &c.cur_xy);
  return c;
}

TrackingPipeline::RotationCheck TrackingPipeline::CheckRotation(const InitCorrespondences& c,
                                                                FrameReport* report) const {
  RotationCheck check;
  if (!RotationOnlyAllowed()) return check;
  ScopedStageTimer t(&report->timings, "rotation");
  const PureRotationResult rotation = rotation_.Estimate(c.ref_xy, c.cur_xy, rectifier_.intrinsics());
  if (!rotation.success) {
    check.reason = rotation.reason;
    return check;
  }
  check.cam_from_world = Rigid3d(rotation.cur_from_ref, Eigen::Vector3d::Zero()) * ref_from_world_;
  check.inliers = static_cast<int>(rotation.inliers.size());
  check.parallax_px = TwoViewInitializer::JudgedParallax(rotation.parallax_px);
  return check;
}

void TrackingPipeline::ReportRotation(const RotationCheck& rotation, FrameReport* report) {
  if (!rotation.cam_from_world) return;
  cam_from_world_ = *rotation.cam_from_world;
  report->state = TrackingState::kRotationOnly;
  report->has_pose = true;
  report->world_from_cam = rotation.cam_from_world->Inverse();
  report->inliers = rotation.inliers;
}

bool TrackingPipeline::RenewReferenceIfThin(const RotationCheck& rotation, const cv::Mat& gray, FrameReport* report) {
  int in_reference = 0;
  for (const Track& tr : tracks_) in_reference += tr.in_reference;
  // A reference with few features to begin with keeps the fraction of them it could always keep.
  const int needed =
      std::max(options_.initializer.min_correspondences,
               std::min(options_.min_init_reference_tracks,
                        static_cast<int>(std::ceil(options_.min_init_track_ratio * reference_features_))));
  if (in_reference >= needed) {
    if (tracks_.size() < options_.min_init_track_ratio * reference_features_) {
      const size_t before = tracks_.size();
      AddFeatures(gray, /*posed=*/false, report);  // where features left the view
      for (size_t i = before; i < tracks_.size(); ++i) tracks_[i].in_reference = false;
    }
    return false;
  }
  if (rotation.cam_from_world) {
    ref_from_world_ = *rotation.cam_from_world;  // the new reference carries the orientation on
  } else if (RotationOnlyAllowed() && world_posed_) {
    // The orientation chain breaks: the next map gets a fresh world frame (NEW_MAP) unless the
    // world's origin frame can be posed in it when it initialises (ReanchorAtWorldOrigin).
    reference_posed_ = false;
    ref_from_world_ = Rigid3d();
    if (!origin_before_break_) origin_before_break_ = origin_;
    origin_ = MapOrigin::kNewWorld;
  }
  // This frame becomes the reference: every track, the corners found now included, is seen in it.
  AddFeatures(gray, /*posed=*/false, report);
  if (static_cast<int>(tracks_.size()) < options_.initializer.min_correspondences) {
    StartReference(gray, report);  // too few even so: start afresh
  } else {
    for (Track& tr : tracks_) {
      tr.ref_pixel = tr.pixel;
      tr.in_reference = true;
    }
    reference_features_ = static_cast<int>(tracks_.size());
    reference_sequence_ = report->sequence;
    RecordWindowFrame(report->sequence);
    ReportRotation(rotation, report);
  }
  report->note = absl::StrCat(rotation.cam_from_world ? "rotation only: " : "", "the reference frame kept ",
                              in_reference, " tracks (", needed, " needed); took a new one");
  return true;
}

bool TrackingPipeline::ParallaxGate(const InitCorrespondences& c, const RotationCheck& rotation,
                                    const std::string& rotation_note, FrameReport* report) const {
  // DiEst (thesis 4.2.8), its feature form once tracking runs: is there parallax enough?
  ParallaxDecision parallax;
  {
    ScopedStageTimer t(&report->timings, "diest");
    const absl::StatusOr<FeatureDisplacement> displacement = MedianFeatureDisplacement(c.ref_px, c.cur_px);
    DisparityEstimatorOptions diest;
    diest.min_parallax_px = options_.min_init_parallax_px;
    parallax = DecideParallax(displacement.ok() ? displacement->median_px : 0.0, diest);
  }
  if (!parallax.enough) {
    report->note = absl::StrCat(rotation_note, "waiting for parallax: median displacement ", parallax.disparity_px,
                                " px < ", parallax.threshold_px, " px (DiEst)");
    return false;
  }
  // The initialiser refuses a pair whose judged parallax is below its bound; while the
  // rotation-compensated displacements are far below that, it is not run (half the bound: a
  // rotation fit absorbs some of a small translation's parallax).
  const double needed_px = 0.5 * initializer_.MinParallaxPx(focal_px_);
  if (rotation.cam_from_world && rotation.parallax_px < needed_px) {
    report->note = absl::StrCat(rotation_note, "waiting for parallax: ", rotation.parallax_px,
                                " px after the rotation < ", needed_px, " px");
    return false;
  }
  return true;
}

void TrackingPipeline::TryInitialize(const cv::Mat& gray, FrameReport* report) {
  report->state = origin_ == MapOrigin::kAfterLoss ? TrackingState::kLost : TrackingState::kInitializing;
  const InitCorrespondences c = CollectInitCorrespondences();
  // ROTATION_ONLY: does a pure rotation from the reference explain the tracks?
  const RotationCheck rotation = CheckRotation(c, report);
  if (RenewReferenceIfThin(rotation, gray, report)) return;
  RecordWindowFrame(report->sequence);
  const std::string rotation_note =
      rotation.cam_from_world ? absl::StrCat("rotation only (", rotation.inliers, " of ", tracks_.size(), " tracks); ")
      : rotation.reason.empty() ? std::string()
                                : absl::StrCat(rotation.reason, "; ");
  if (!ParallaxGate(c, rotation, rotation_note, report)) {
    ReportRotation(rotation, report);
    return;
  }
  TwoViewResult two_view;
  {
    ScopedStageTimer t(&report->timings, "init");
    two_view = initializer_.Initialize(c.ref_xy, c.cur_xy, rectifier_.intrinsics());
  }
  if (!two_view.success) {
    report->note = absl::StrCat(rotation_note, "initialisation refused: ", two_view.reason);
    ReportRotation(rotation, report);
    return;
  }
  CreateMap(two_view, c, gray, report);
}

void TrackingPipeline::CreateMap(const TwoViewResult& two_view, const InitCorrespondences& c, const cv::Mat& gray,
                                 FrameReport* report) {
  // Scale: 1 for the first map; after a loss, carried over from the scene depth so the chained
  // trajectory keeps roughly the same units.
  const bool after_loss = origin_ == MapOrigin::kAfterLoss;
  double scale = 1.0;
  if (after_loss && last_median_depth_ > 0.0) {
    std::vector<double> depths;
    for (const auto& x : two_view.points_ref) depths.push_back(x.z());
    const double d = Median(depths);
    if (d > 0.0) scale = last_median_depth_ / d;
  }
  const Rigid3d world_from_ref = ref_from_world_.Inverse();
  Rigid3d cur_from_ref = two_view.cur_from_ref;
  cur_from_ref.translation *= scale;

  cam_from_world_ = cur_from_ref * ref_from_world_;
  std::vector<uint64_t> new_ids(tracks_.size(), 0);
  for (size_t k = 0; k < two_view.point_indices.size(); ++k) {
    new_ids[c.track[two_view.point_indices[k]]] = map_.AddPoint(world_from_ref * (scale * two_view.points_ref[k]));
  }
  for (Track& tr : tracks_) {  // born in this frame unless seen in the reference (ReviseWindowPoses may say earlier)
    tr.birth_xy = rectifier_.ToNormalized(tr.pixel);
    tr.birth_cam_from_world = cam_from_world_;
  }
  for (size_t k = 0; k < c.track.size(); ++k) {
    // Unmatched tracks keep their reference observation as their birth: the longest baseline.
    tracks_[c.track[k]].birth_xy = c.ref_xy[k];
    tracks_[c.track[k]].birth_cam_from_world = ref_from_world_;
  }
  for (size_t i = 0; i < tracks_.size(); ++i) {
    tracks_[i].point_id = new_ids[i];
    tracks_[i].birth_posed = true;
  }
  Apply(TrackerEvent::kMapInitialized);
  map_.CountKeyframes(2);
  report->note = absl::StrCat("initialised: ", two_view.inliers, " inliers, parallax ", two_view.parallax_deg, " deg");
  report->has_pose = true;
  report->inliers = two_view.inliers;
  report->keyframe = true;
  ReviseWindowPoses(report);
  const bool broke = origin_before_break_.has_value();
  const bool reanchored = ReanchorAtWorldOrigin(report);
  if (broke && reanchored) origin_ = *origin_before_break_;  // the world frame is kept after all
  if (broke && !reanchored) reported_poses_.Clear();         // a fresh world frame
  origin_before_break_.reset();
  report->state = origin_ == MapOrigin::kFirst ? TrackingState::kTracking : TrackingState::kNewMap;
  if (reanchored) absl::StrAppend(&report->note, "; in the world frame of the first reference");
  origin_ = MapOrigin::kFirst;
  report->world_from_cam = cam_from_world_.Inverse();
  AddKeyframe(gray, report);
  if (bundle_adjuster_) AdjustLocalBundle(report);
  AddFeatures(gray, /*posed=*/true, report, map_.keyframes().back().id);
}

void TrackingPipeline::TrackPose(const cv::Mat& gray, FrameReport* report) {
  std::vector<size_t> with_point;
  std::vector<Eigen::Vector3d> points;
  std::vector<cv::Point2f> pixels;
  for (size_t i = 0; i < tracks_.size(); ++i) {
    if (tracks_[i].point_id == 0) continue;
    with_point.push_back(i);
    points.push_back(map_.Point(tracks_[i].point_id));
    pixels.push_back(tracks_[i].pixel);
  }
  PnpResult pnp;
  {
    ScopedStageTimer t(&report->timings, "pnp");
    const Rigid3d predicted = motion_.Predict(cam_from_world_, timestamp_s_);
    double scene_depth = 0.0;  // for the rows of features with no map point yet
    const std::optional<CameraVelocity> velocity = motion_.Velocity(cam_from_world_);
    if (velocity && rectifier_.intrinsics().readout_s > 0.0) {
      std::vector<double> depths;
      depths.reserve(points.size());
      for (const Eigen::Vector3d& x : points) depths.push_back((predicted * x).z());
      scene_depth = depths.empty() ? 0.0 : Median(depths);
      shutter_ = ShutterCorrection(rectifier_.intrinsics(), *velocity, scene_depth);
    }
    pnp = EstimateShutteredPose(points, pixels, predicted);
    // The rows' shift follows this frame's motion, which the motion model only predicted: once
    // more with the velocity the pose just found gives.
    const std::optional<CameraVelocity> measured =
        pnp.success && shutter_.active() ? motion_.VelocityTo(cam_from_world_, pnp.cam_from_world, timestamp_s_)
                                         : std::nullopt;
    if (measured) {
      shutter_ = ShutterCorrection(rectifier_.intrinsics(), *measured, scene_depth);
      PnpResult again = EstimateShutteredPose(points, pixels, pnp.cam_from_world);
      if (again.success) pnp = std::move(again);
    }
  }
  if (!pnp.success) {
    // Lost: remember the scene depth, then re-initialise from the last known pose.
    std::vector<double> depths;
    depths.reserve(points.size());
    for (const auto& x : points) depths.push_back((cam_from_world_ * x).z());
    last_median_depth_ = Median(depths);
    ref_from_world_ = cam_from_world_;
    Apply(TrackerEvent::kLost);
    origin_ = MapOrigin::kAfterLoss;
    StartReference(gray, report);
    report->state = TrackingState::kLost;
    report->note = absl::StrCat("tracking lost: ", pnp.reason);
    return;
  }
  motion_.Tracked(cam_from_world_, pnp.cam_from_world, timestamp_s_);
  cam_from_world_ = pnp.cam_from_world;
  report->state = TrackingState::kTracking;
  report->has_pose = true;
  report->world_from_cam = cam_from_world_.Inverse();
  report->inliers = static_cast<int>(pnp.inliers.size());

  // Tracks whose point disagrees with the pose are mismatches: drop them.
  std::vector<unsigned char> inlier(with_point.size(), 0);
  for (int k : pnp.inliers) inlier[k] = 1;
  std::vector<unsigned char> drop(tracks_.size(), 0);
  for (size_t k = 0; k < with_point.size(); ++k) {
    if (!inlier[k]) drop[with_point[k]] = 1;
  }
  size_t kept = 0;
  for (size_t i = 0; i < tracks_.size(); ++i) {
    if (drop[i]) {
      map_.CountRejection(tracks_[i].point_id);
      map_.ReleasePoint(tracks_[i].point_id);
      continue;
    }
    tracks_[kept++] = tracks_[i];
  }
  tracks_.resize(kept);

  TriangulateNewPoints(report);

  int with_points = 0;
  for (const Track& tr : tracks_) with_points += tr.point_id != 0;
  bool moved_on = false;
  if (options_.keyframe_baseline_ratio > 0.0 && !map_.empty()) {
    const Rigid3d& key = map_.keyframes().back().cam_from_world;
    const double baseline = (cam_from_world_.Inverse().translation - key.Inverse().translation).norm();
    std::vector<double> depths;
    depths.reserve(points.size());
    for (const Eigen::Vector3d& x : points) depths.push_back((cam_from_world_ * x).z());
    moved_on = !depths.empty() && baseline > options_.keyframe_baseline_ratio * Median(depths);
  }
  // A keyframe brings new corners: while the tracks still fill nearly all the image holds there
  // is no room for them, and the keyframe would only cost FeEx and ORB time. What it holds is
  // what the last detection left, not max_features: a 320x240 image holds ~330 corners 12 px
  // apart, and judged against 500 alone nearly every frame was a keyframe.
  const bool room = tracks_.size() < 0.9 * feature_capacity_;
  const double few = std::min(options_.keyframe_tracked_ratio * options_.features.max_features,
                              options_.keyframe_capacity_ratio * feature_capacity_);
  if (moved_on || (room && with_points < few)) {
    AddKeyframe(gray, report);
    CullPoints(report);
    if (loop_closer_) CloseLoops(report, /*at_keyframe=*/true);
    if (bundle_adjuster_) AdjustLocalBundle(report);
    AddFeatures(gray, /*posed=*/true, report, map_.keyframes().back().id);
    report->keyframe = true;
    map_.CountKeyframes(1);
  }
}

PnpResult TrackingPipeline::EstimateShutteredPose(const std::vector<Eigen::Vector3d>& points,
                                                  const std::vector<cv::Point2f>& pixels,
                                                  const Rigid3d& predicted) const {
  std::vector<double> depths;
  if (shutter_.active()) {
    depths.reserve(points.size());
    for (const Eigen::Vector3d& x : points) depths.push_back((predicted * x).z());
  }
  std::vector<Eigen::Vector2d> xy;
  NormalizeThisFrame(pixels, &xy, &depths);
  return pnp_.Estimate(points, xy, rectifier_.intrinsics(), predicted);
}

void TrackingPipeline::TriangulateNewPoints(FrameReport* report) {
  ScopedStageTimer t(&report->timings, "triangulate");
  TriangulationChecks checks;
  checks.min_parallax_deg = options_.min_triangulation_parallax_deg;
  checks.max_reprojection_norm = options_.max_triangulation_reprojection_px / focal_px_;
  for (Track& tr : tracks_) {
    if (tr.point_id != 0 || !tr.birth_posed) continue;
    const Eigen::Vector2d xy = NormalizeThisFrame(tr.pixel);
    if (RayAngleDeg(tr.birth_cam_from_world, tr.birth_xy, cam_from_world_, xy) <
        options_.min_triangulation_parallax_deg) {
      continue;
    }
    const auto x = TriangulateChecked(tr.birth_cam_from_world, cam_from_world_, tr.birth_xy, xy, checks);
    if (!x) continue;
    tr.point_id = map_.AddPoint(*x);
  }
}

void TrackingPipeline::AddFeatures(const cv::Mat& gray, bool posed, FrameReport* report, uint64_t birth_keyframe) {
  ScopedStageTimer t(&report->timings, "feex");
  std::vector<cv::Point2f> existing(tracks_.size());
  for (size_t i = 0; i < tracks_.size(); ++i) existing[i] = tracks_[i].pixel;
  const std::vector<cv::Point2f> fresh =
      frame_derivatives_.Of(gray) ? extractor_.Detect(frame_derivatives_, existing) : extractor_.Detect(gray, existing);
  std::vector<Eigen::Vector2d> xy;
  NormalizeThisFrame(fresh, &xy);
  for (size_t i = 0; i < fresh.size(); ++i) {
    Track tr;
    tr.pixel = fresh[i];
    tr.ref_pixel = fresh[i];
    tr.birth_xy = xy[i];
    tr.birth_cam_from_world = cam_from_world_;
    tr.birth_posed = posed;
    tr.birth_keyframe = birth_keyframe;
    tr.track_id = next_track_id_++;
    tracks_.push_back(tr);
  }
  const int max_features = options_.features.max_features;
  feature_capacity_ = std::clamp(static_cast<int>(tracks_.size()), max_features / 4, max_features);
}

void TrackingPipeline::CullPoints(FrameReport* report) {
  ScopedStageTimer t(&report->timings, "cull");
  const CullDecision bad = CullBadPoints(focal_px_, options_.culling, &map_);
  if (bad.points.empty()) return;
  const std::unordered_set<uint64_t> culled(bad.points.begin(), bad.points.end());
  for (Track& tr : tracks_) {
    if (culled.count(tr.point_id)) tr.point_id = 0;  // the track may triangulate afresh
  }
  report->culled_points = static_cast<int>(bad.points.size());
}

void TrackingPipeline::AddKeyframe(const cv::Mat& gray, FrameReport* report) {
  ScopedStageTimer t(&report->timings, "orb");
  std::vector<cv::Point2f> pixels;
  std::vector<uint64_t> ids;
  for (const Track& tr : tracks_) {
    if (tr.point_id == 0) continue;
    pixels.push_back(tr.pixel);
    ids.push_back(tr.point_id);
  }
  std::vector<int> kept;
  OrbFeatures described = DescribePoints(gray, pixels, &kept);
  Keyframe keyframe;
  keyframe.cam_from_world = cam_from_world_;
  keyframe.sequence = report->sequence;
  std::vector<double> depths;
  if (shutter_.active()) {
    for (int k : kept) depths.push_back((cam_from_world_ * map_.Point(ids[k])).z());
  }
  NormalizeThisFrame(described.points, &keyframe.xy, &depths);
  keyframe.pixels = std::move(described.points);
  keyframe.descriptors = described.descriptors;
  for (int k : kept) keyframe.point_ids.push_back(ids[k]);
  // Points only the dropped oldest keyframe described, and no track follows, leave the map.
  std::unordered_set<uint64_t> tracked;
  for (const Track& tr : tracks_) tracked.insert(tr.point_id);
  map_.AddKeyframe(std::move(keyframe), tracked);
}

void TrackingPipeline::CollectLocalBundle(FrameReport* report) {
  const Stopwatch wait;
  std::optional<BundleResult> done = bundle_adjuster_->Collect();
  report->timings.Add("ba_wait", wait.ElapsedMicros());
  if (!done) return;
  report->timings.Add("ba", done->micros);
  ApplyAdjustment(*done);
}

void TrackingPipeline::ApplyAdjustment(const BundleResult& done) {
  if (!done.usable) return;
  const std::optional<Rigid3d> new_from_old_world = NewestKeyframeCorrection(done, map_);
  const std::unordered_map<uint64_t, Rigid3d> moved = ApplyBundle(done, &map_);
  // Tracks born in an adjusted keyframe triangulate from its adjusted pose.
  for (Track& tr : tracks_) {
    const auto it = moved.find(tr.birth_keyframe);
    if (it != moved.end()) tr.birth_cam_from_world = it->second;
  }
  if (new_from_old_world) FollowNewestKeyframe(*new_from_old_world, done);
}

void TrackingPipeline::FollowNewestKeyframe(const Rigid3d& new_from_old_world, const BundleResult& result) {
  const Rigid3d old_from_new_world = new_from_old_world.Inverse();
  const uint64_t newest = *std::max_element(result.keyframe_ids.begin(), result.keyframe_ids.end());
  for (const Keyframe& keyframe : map_.keyframes()) {
    if (keyframe.id <= newest) continue;  // adjusted, or older than the window and held
    Keyframe* since = map_.FindKeyframe(keyframe.id);
    since->cam_from_world = since->cam_from_world * old_from_new_world;
  }
  std::unordered_set<uint64_t> carried;
  for (Track& tr : tracks_) {
    if (tr.point_id != 0 && !result.points_world.count(tr.point_id) && map_.HasPoint(tr.point_id) &&
        carried.insert(tr.point_id).second) {
      map_.MovePoint(tr.point_id, new_from_old_world * map_.Point(tr.point_id));
    }
    if (tr.birth_posed && tr.birth_keyframe > newest) {
      tr.birth_cam_from_world = tr.birth_cam_from_world * old_from_new_world;
    }
  }
  const Rigid3d before = cam_from_world_;
  cam_from_world_ = cam_from_world_ * old_from_new_world;
  motion_.Rebase(before, cam_from_world_);
}

void TrackingPipeline::AdjustLocalBundle(FrameReport* report) {
  CollectLocalBundle(report);
  // The newest window with every observation of its points, the older keyframes held fixed: a
  // point keeps the long baseline it was triangulated on, and the gauge is held.
  if (std::optional<BundleProblem> window = LocalBundleWindow(map_, options_.bundle_adjustment, focal_px_)) {
    bundle_adjuster_->Submit(std::move(*window));
  }
}

void TrackingPipeline::ApplyGlobalAdjustment(const BundleResult& done, FrameReport* report) {
  if (done.keyframe_ids.empty()) return;
  if (bundle_adjuster_) bundle_adjuster_->Cancel();  // its window is from before
  // Which keyframe placed each point (the oldest describing it), and where everything was.
  std::unordered_map<uint64_t, uint64_t> owner;
  std::unordered_map<uint64_t, Rigid3d> before;
  for (const Keyframe& k : map_.keyframes()) {
    before[k.id] = k.cam_from_world;
    for (uint64_t id : k.point_ids) owner.emplace(id, k.id);
  }
  const Map::PointTable points_before = map_.points_world();
  const std::unordered_map<uint64_t, Rigid3d> adjusted = ApplyBundle(done, &map_);
  // How the world moved under each adjusted keyframe: its new pose, and the change of unit its
  // camera sees (the median ratio of its points' distances after and before: a bundle moves a
  // monocular map's scale too, and what tracking made since must take it along).
  std::unordered_map<uint64_t, Sim3d> new_from_old;
  uint64_t newest = 0;
  for (const Keyframe& k : map_.keyframes()) {
    const auto now = adjusted.find(k.id);
    if (now == adjusted.end()) continue;
    std::vector<double> ratios;
    for (uint64_t id : k.point_ids) {
      const auto after = done.points_world.find(id);
      const auto was = points_before.find(id);
      if (after == done.points_world.end() || was == points_before.end()) continue;
      const double d = (before.at(k.id) * was->second).norm();
      if (d > 0.0) ratios.push_back((now->second * after->second).norm() / d);
    }
    const double unit = ratios.empty() ? 1.0 : Median(ratios);
    new_from_old[k.id] = Sim3d(now->second).Inverse() *
                         Sim3d(unit, Eigen::Quaterniond::Identity(), Eigen::Vector3d::Zero()) * Sim3d(before.at(k.id));
    newest = std::max(newest, k.id);
  }
  if (newest == 0) return;
  const Sim3d carry = new_from_old.at(newest);  // for what tracking made since the snapshot
  auto carry_pose = [&](const Rigid3d& cam_from_world) {
    return RigidCamFromWorld(Sim3d(cam_from_world) * carry.Inverse());
  };
  std::vector<WorldCorrection> world_moved;
  for (const Keyframe& k : map_.keyframes()) {
    if (!adjusted.count(k.id)) {
      if (k.id > newest) {  // made since the snapshot
        map_.FindKeyframe(k.id)->cam_from_world = carry_pose(k.cam_from_world);
        new_from_old[k.id] = carry;
      } else {  // in the snapshot without an observation the bundle used: it stays
        new_from_old[k.id] = Sim3d();
      }
    }
    world_moved.push_back({k.sequence, new_from_old.at(k.id)});
  }
  // Points the bundle did not hold (seen once, or made since) move with the keyframe that placed
  // them; those only a track follows, with the newest.
  std::vector<std::pair<uint64_t, Eigen::Vector3d>> moved_points;
  for (const auto& [id, x] : map_.points_world()) {
    if (done.points_world.count(id)) continue;
    const auto placed = owner.find(id);
    moved_points.emplace_back(id, (placed != owner.end() ? new_from_old.at(placed->second) : carry) * x);
  }
  for (const auto& [id, x] : moved_points) map_.MovePoint(id, x);
  for (Track& tr : tracks_) {
    if (!tr.birth_posed) continue;
    const auto born = adjusted.find(tr.birth_keyframe);
    if (born != adjusted.end()) {
      tr.birth_cam_from_world = born->second;
    } else if (tr.birth_keyframe == 0 || tr.birth_keyframe > newest) {  // born since the snapshot
      tr.birth_cam_from_world = carry_pose(tr.birth_cam_from_world);
    }
  }
  const Rigid3d was = cam_from_world_;
  cam_from_world_ = carry_pose(cam_from_world_);
  motion_.Rebase(was, cam_from_world_);
  if (report->has_pose) report->world_from_cam = cam_from_world_.Inverse();
  MoveReportedWorld(std::move(world_moved), report);
}

void TrackingPipeline::MoveReportedWorld(std::vector<WorldCorrection> world_moved, FrameReport* report) {
  // Every pose reported in the world frame follows the keyframe made at or before its frame.
  reported_poses_.Move([&](uint64_t sequence) { return CorrectionAt(world_moved, sequence); });
  reexpress_poses_ = true;
  report->world_moved = std::move(world_moved);
}

void TrackingPipeline::DropLoopJob(bool forget_places) {
  if (!loop_closer_) return;
  if (forget_places) {
    loop_closer_->Reset();
  } else {
    loop_closer_->Cancel();
  }
  loop_submitted_at_.reset();
  if (global_adjuster_) global_adjuster_->Cancel();
  global_ba_submitted_at_.reset();
}

void TrackingPipeline::CloseLoops(FrameReport* report, bool at_keyframe) {
  if (global_ba_submitted_at_ &&
      report->sequence >= *global_ba_submitted_at_ + options_.loop_closer.global_ba_after_frames) {
    const Stopwatch wait;
    std::optional<BundleResult> done = global_adjuster_->Collect();
    report->timings.Add("gba_wait", wait.ElapsedMicros());
    global_ba_submitted_at_.reset();
    if (done) {
      report->timings.Add("gba", done->micros);
      if (done->usable) ApplyGlobalAdjustment(*done, report);
      report->loop_note = absl::StrCat("global bundle adjustment after the loop: ", done->keyframe_ids.size(),
                                       " keyframes, ", done->observations, " observations, rms ", done->initial_rms_px,
                                       " -> ", done->final_rms_px, " px", done->usable ? "" : " (not applied)");
    }
  }
  const int after = options_.loop_closer.apply_after_frames;
  if (loop_submitted_at_) {
    std::optional<LoopCloserResult> done;
    if (after == 0) {
      done = loop_closer_->Poll();
    } else if (report->sequence >= *loop_submitted_at_ + after) {
      const Stopwatch wait;
      done = loop_closer_->Collect();
      report->timings.Add("loop_wait", wait.ElapsedMicros());
    }
    if (done) {
      loop_submitted_at_.reset();
      report->timings.Add("loop", done->micros);
      report->loop_note = done->note;
      if (done->closure) ApplyLoopClosure(*done->closure, report);
    }
  }
  if (at_keyframe && !loop_submitted_at_ && loop_closer_->Submit({map_.Described(), focal_px_})) {
    loop_submitted_at_ = report->sequence;
  }
}

void TrackingPipeline::ApplyLoopClosure(const LoopClosure& closure, FrameReport* report) {
  // A local window submitted before is in the world the closure replaced.
  if (bundle_adjuster_) bundle_adjuster_->Cancel();
  const auto carried = closure.new_from_old_world.find(closure.newest_keyframe);
  if (carried == closure.new_from_old_world.end()) return;
  const Sim3d carry = carried->second;  // for what tracking added since the snapshot
  auto carry_pose = [&](const Rigid3d& cam_from_world) {
    return RigidCamFromWorld(Sim3d(cam_from_world) * carry.Inverse());
  };
  // The world under each keyframe, by the frame it was made at (the keyframes are in order).
  std::vector<WorldCorrection> world_moved;
  for (const Keyframe& k : map_.keyframes()) {
    const auto it = closure.new_from_old_world.find(k.id);
    if (it != closure.new_from_old_world.end()) world_moved.push_back({k.sequence, it->second});
  }
  // Points: where the closure put them; the newer ones move with the newest keyframe.
  for (auto& [id, x] : closure.points_world) map_.MovePoint(id, x);
  std::unordered_map<uint64_t, uint64_t> became;
  for (const auto& [from, into] : closure.merged) {
    if (!map_.HasPoint(into)) continue;
    if (map_.HasPoint(from)) map_.MergePoint(from, into);
    became[from] = into;
  }
  std::vector<std::pair<uint64_t, Eigen::Vector3d>> newer;
  for (const auto& [id, x] : map_.points_world()) {
    if (!closure.points_world.count(id)) newer.emplace_back(id, carry * x);
  }
  for (const auto& [id, x] : newer) map_.MovePoint(id, x);
  for (const Keyframe& k : map_.keyframes()) {
    Keyframe* live = map_.FindKeyframe(k.id);
    const auto it = closure.keyframe_cam_from_world.find(k.id);
    live->cam_from_world = it != closure.keyframe_cam_from_world.end() ? it->second : carry_pose(k.cam_from_world);
  }
  for (Track& tr : tracks_) {
    if (const auto it = became.find(tr.point_id); it != became.end()) tr.point_id = it->second;
    if (!tr.birth_posed) continue;
    const auto born = closure.keyframe_cam_from_world.find(tr.birth_keyframe);
    tr.birth_cam_from_world =
        born != closure.keyframe_cam_from_world.end() ? born->second : carry_pose(tr.birth_cam_from_world);
  }
  const Rigid3d before = cam_from_world_;
  cam_from_world_ = carry_pose(cam_from_world_);
  motion_.Rebase(before, cam_from_world_);
  if (report->has_pose) report->world_from_cam = cam_from_world_.Inverse();
  MoveReportedWorld(std::move(world_moved), report);
  report->loop_closed = true;
  if (global_adjuster_) {  // the merged points tie the loop's ends: adjust it all, off this thread
    global_adjuster_->Cancel();
    if (std::optional<BundleProblem> all =
            GlobalBundleWindow(map_, options_.loop_closer.global_bundle_adjustment, focal_px_)) {
      global_adjuster_->Submit(std::move(*all));
      global_ba_submitted_at_ = report->sequence;
    }
  }
  const LoopCandidate& loop = closure.loop;
  report->loop_note = absl::StrCat("loop closed: keyframe ", loop.query_keyframe, " sees keyframe ",
                                   loop.matched_keyframe, "'s place again (", loop.point_pairs.size(),
                                   " points merged); drift ", closure.drift_position, " map units, ", closure.drift_deg,
                                   " deg, scale ", closure.drift_scale, "; ", closure.micros / 1000, " ms");
}

bool TrackingPipeline::TryRelocalize(const cv::Mat& gray, FrameReport* report) {
  if (map_.empty()) return false;
  Relocalization found;
  {
    ScopedStageTimer t(&report->timings, "reloc");
    found = Relocalize(gray, map_, reloc_extractor_, rectifier_, pnp_, options_.relocalizer);
  }
  if (!found.success) {
    report->note = found.reason;
    return false;
  }
  ResumeAt(found, gray, report);
  report->note =
      absl::StrCat("relocalised against keyframe ", found.keyframe_id, ": ", found.pixels.size(), " map points");
  return true;
}

void TrackingPipeline::ResumeAt(const Relocalization& found, const cv::Mat& gray, FrameReport* report) {
  for (const Track& tr : tracks_) {
    if (tr.point_id != 0) map_.ReleasePoint(tr.point_id);
  }
  tracks_.clear();
  cam_from_world_ = found.cam_from_world;
  std::vector<Eigen::Vector2d> xy;
  rectifier_.ToNormalized(found.pixels, &xy);
  for (size_t i = 0; i < found.pixels.size(); ++i) {
    Track tr;
    tr.pixel = tr.ref_pixel = found.pixels[i];
    tr.birth_xy = xy[i];
    tr.birth_cam_from_world = cam_from_world_;
    tr.birth_posed = true;
    tr.point_id = found.point_ids[i];
    tr.track_id = next_track_id_++;
    tracks_.push_back(tr);
  }
  Apply(TrackerEvent::kRelocalized);
  origin_ = MapOrigin::kFirst;
  report->state = TrackingState::kRelocalized;
  report->has_pose = true;
  report->world_from_cam = cam_from_world_.Inverse();
  report->inliers = static_cast<int>(found.pixels.size());
  AddFeatures(gray, /*posed=*/true, report);
}

void TrackingPipeline::ArchiveCurrentMap() {
  if (bundle_adjuster_) bundle_adjuster_->Cancel();  // its window is in this map
  DropLoopJob(/*forget_places=*/true);               // and its places
  // Only the points a keyframe describes: nothing else could be matched against later.
  archive_.Add(map_.Described());
  map_.Clear();
  tracks_.clear();
}

bool TrackingPipeline::TryArchivedMaps(const cv::Mat& gray, bool shot_boundary, FrameReport* report) {
  if (archive_.empty()) return false;
  // Untracked frames always try (they have nothing else); tracked ones every every_frames-th.
  const bool tracking = phase_ == TrackerPhase::kTracking;
  const bool due = shot_boundary || !tracking || ++frames_since_archive_try_ >= options_.map_archive.every_frames;
  if (!due) return false;
  frames_since_archive_try_ = 0;
  ArchiveRelocalization found;
  {
    ScopedStageTimer t(&report->timings, "reloc_archive");
    // A frame with a pose of its own can wait for a better view, so it is described as the
    // tracker detects (cheaper); a lost or joining frame gets the denser corners.
    found = archive_.Relocalize(DescribeFrame(gray, tracking ? extractor_ : reloc_extractor_), rectifier_, pnp_);
  }
  if (found.index < 0) {  // the frame's own stages say what it is
    archive_reason_ = found.relocalization.reason;
    return false;
  }
  // The archived map becomes current; the one it replaces (if it has keyframes) is archived.
  Map map = archive_.Take(found.index);
  const uint64_t map_id = map.archive_id;
  const bool joined = phase_ == TrackerPhase::kJoining;
  ArchiveCurrentMap();
  // Another camera's map numbers its points itself: new points here must not reuse its ids.
  map_.Adopt(std::move(map));
  pending_scale_ = map_.scale_is_metric() ? std::nullopt : standing_scale_;
  refining_scale_.reset();
  reported_poses_.Clear();  // that map's world frame
  reexpress_poses_ = false;
  ref_from_world_ = Rigid3d();
  last_median_depth_ = 0.0;
  ResumeAt(found.relocalization, gray, report);
  report->note =
      absl::StrCat(joined ? "joined the session's map" : "relocalised into the map before the cut", " (archived map ",
                   map_id, ", keyframe ", found.relocalization.keyframe_id, "): ", found.relocalization.pixels.size(),
                   " of ", found.relocalization.matches, " matched map points");
  return true;
}

std::shared_ptr<const Map> TrackingPipeline::SnapshotMap() const {
  if (map_.empty()) return nullptr;
  return std::make_shared<const Map>(map_.Described());
}

void TrackingPipeline::JoinSharedMap(const Map& map) {
  if (phase_ != TrackerPhase::kJoining) return;  // joined already, or never asked to
  archive_.Clear();
  archive_.Add(map);
}

void TrackingPipeline::FillCounts(FrameReport* report) const {
  report->features = static_cast<int>(tracks_.size());
  report->map_points = map_.num_points();
  report->keyframes = map_.keyframes_made();
  report->tracks.resize(tracks_.size());
  for (size_t i = 0; i < tracks_.size(); ++i) report->tracks[i] = {tracks_[i].pixel, tracks_[i].point_id};
}

}  // namespace marrt
