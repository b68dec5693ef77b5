#include "server/core/pipeline/ar_register.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "server/core/register/depth_reprojector.h"
#include "server/core/register/jpeg_encoder.h"
#include "server/core/register/model_view.h"
#include "server/core/util/field_error.h"

namespace marrt {
absl::Status RegisterOptions::Check() const {
  if (absl::Status s = depth.Check(); !s.ok()) return PrefixField(s, "depth");
  if (absl::Status s = anchors.Check(); !s.ok()) return PrefixField(s, "anchors");
  if (absl::Status s = inserter.Check(); !s.ok()) return PrefixField(s, "inserter");
  if (!(near_fraction > 0.0)) return InvalidField("near_fraction", "must be > 0");
  if (!(far_fraction > near_fraction)) return InvalidField("far_fraction", "must be > near_fraction");
  return absl::OkStatus();
}

ArRegister::ArRegister(const CameraIntrinsics& camera, const RegisterOptions& options, const RegisterOutputs& outputs)
    : camera_(camera), options_(options), outputs_(outputs), mapper_(camera, options.depth) {
  const int w = options.depth.estimator.working_width > 0 ? options.depth.estimator.working_width : camera.width;
  const int h = std::max(1, static_cast<int>(std::lround(static_cast<double>(camera.height) * w / camera.width)));
  depth_camera_ = camera.Resized(w, h);
}

absl::StatusOr<std::unique_ptr<ArRegister>> ArRegister::Create(
    const CameraIntrinsics& camera, const RegisterOptions& options, const RegisterOutputs& outputs,
    const std::vector<std::pair<std::string, Rigid3d>>& anchors, const std::vector<RegisterModel>& models) {
  if (absl::Status s = options.Check(); !s.ok()) return s;
  if (outputs.depth_every < 1) return InvalidField("outputs.depth.every_n_frames", "must be >= 1");
  if (outputs.composite_every < 1) return InvalidField("outputs.composite.every_n_frames", "must be >= 1");
  std::unique_ptr<ArRegister> reg(new ArRegister(camera, options, outputs));
  reg->map_depth_ = outputs.depth || outputs.composite || !models.empty();
  for (size_t i = 0; i < anchors.size(); ++i) {
    if (absl::Status s = reg->scene_.SetAnchor(anchors[i].first, anchors[i].second); !s.ok()) {
      return PrefixField(s, absl::StrCat("anchors[", i, "]"));
    }
  }
  for (size_t i = 0; i < models.size(); ++i) {
    if (absl::Status s = reg->scene_.AddModel(models[i].placement); !s.ok()) {
      return PrefixField(s, absl::StrCat("models[", i, "]"));
    }
  }
  if (outputs.composite) {
    absl::StatusOr<std::unique_ptr<Inserter>> inserter = Inserter::Create(camera, options.inserter);
    if (!inserter.ok()) {
      return absl::FailedPreconditionError(
          absl::StrCat("composited frames need an OpenGL ES 3 context: ", inserter.status().message()));
    }
    reg->inserter_ = std::move(*inserter);
    for (size_t i = 0; i < models.size(); ++i) {
      if (absl::Status s = reg->inserter_->AddModel(models[i].placement.model_id, models[i].mesh); !s.ok()) {
        return PrefixField(s, absl::StrCat("models[", i, "]"));
      }
    }
  }
  return reg;
}

void ArRegister::Reset() {
  mapper_.Clear();
  posed_ = false;
  current_depth_.reset();
}

void ArRegister::Rescale(double factor) {
  mapper_.Rescale(factor);
  scene_.Rescale(factor);
  cam_from_world_.translation *= factor;
  for (Eigen::Vector3d& x : points_in_view_) x *= factor;
  current_depth_.reset();
}

const cv::Mat& ArRegister::CurrentDepth() {
  if (!current_depth_) {
    const std::shared_ptr<const DepthKeyframe> key = mapper_.Latest();
    current_depth_ =
        key ? ReprojectDepth(key->depth, cam_from_world_ * key->cam_from_world.Inverse(), depth_camera_) : cv::Mat();
  }
  return *current_depth_;
}

RegisterReport ArRegister::Process(const cv::Mat& bgr, const cv::Mat& gray, const FrameReport& report,
                                   const std::vector<Eigen::Vector3d>& points_in_view) {
  RegisterReport out;
  ++frames_;
  current_depth_.reset();
  if (report.map_rescaled_by > 0.0) Rescale(report.map_rescaled_by);
  if (report.state == TrackingState::kNewMap) mapper_.Clear();
  if (!report.world_moved.empty()) {  // the depth keyframes' poses are from before; anchors follow the map
    mapper_.Clear();
    scene_.FollowWorld(report.world_moved);
  }
  posed_ = report.has_pose;
  if (posed_) posed_sequence_ = report.sequence;
  scale_is_metric_ = report.scale_is_metric;
  if (posed_) {
    cam_from_world_ = report.world_from_cam.Inverse();
    points_in_view_ = points_in_view;
    const double median = MedianDepth(cam_from_world_, points_in_view);
    if (median > 0.0) median_depth_ = median;
    // A ROTATION_ONLY pose holds the position: no baseline a depth map could be computed over.
    if (map_depth_ && report.state != TrackingState::kRotationOnly) {
      std::string note;
      const Stopwatch watch;
      const int64_t waited = mapper_.AddFrame(gray, cam_from_world_, points_in_view, report.keyframe, &note);
      out.timings.Add("deest", watch.ElapsedMicros());
      if (waited > 0) out.timings.Add("deest_wait", waited);
      out.note = note;
    }
  }

  const double near = options_.near_fraction * (median_depth_ > 0.0 ? median_depth_ : 1.0);
  const double far = options_.far_fraction * (median_depth_ > 0.0 ? median_depth_ : 1.0);
  std::vector<ModelDraw> draws;
  if (posed_) {
    ScopedStageTimer t(&out.timings, "movic");
    const Eigen::Matrix4d cam_from_world = cam_from_world_.Matrix4();
    for (const VirtualModelPlacement& m : scene_.models()) {
      const absl::StatusOr<Eigen::Matrix4d> world_from_model = scene_.WorldFromModel(m.model_id);
      if (!world_from_model.ok()) continue;  // its anchor is not placed yet
      const Eigen::Matrix4d cam_from_model = cam_from_world * *world_from_model;
      const StandardGlMatrices gl = StandardGlFromCamFromModel(camera_, cam_from_model, near, far);
      out.model_views.push_back({m.model_id, ColumnMajor(gl.model_view), ColumnMajor(gl.projection)});
      draws.push_back({m.model_id, cam_from_model});
    }
  }
  if (outputs_.depth && posed_ && (frames_ - 1) % outputs_.depth_every == 0) {
    ScopedStageTimer t(&out.timings, "depth");
    const cv::Mat& depth = CurrentDepth();
    if (!depth.empty()) {
      absl::StatusOr<std::string> encoded = EncodeDepth(depth, outputs_.depth_encoding);
      if (encoded.ok()) {
        out.depth = std::move(*encoded);
        out.depth_width = depth.cols;
        out.depth_height = depth.rows;
      }
    }
  }
  if (inserter_ && !bgr.empty() && (frames_ - 1) % outputs_.composite_every == 0) {
    ScopedStageTimer t(&out.timings, "insert");
    absl::StatusOr<std::string> jpeg =
        draws.empty() ? EncodeJpeg(bgr, options_.inserter.jpeg_quality)
                      : inserter_->CompositeJpeg(bgr, posed_ ? CurrentDepth() : cv::Mat(), draws, near, far);
    if (jpeg.ok()) {
      out.composite_jpeg = std::move(*jpeg);
    } else {
      out.note = absl::StrCat(out.note.empty() ? "" : "; ", "no composite: ", jpeg.status().message());
    }
  }
  return out;
}

absl::StatusOr<AnchorHit> ArRegister::PlaceAnchor(const std::string& anchor_id, const Eigen::Vector2d& ray_xy) {
  if (anchor_id.empty()) return InvalidField("anchor_id", "is empty");
  if (!posed_) return absl::FailedPreconditionError("the last frame has no pose: nothing to hit-test against");
  HitScene hit_scene;
  hit_scene.cam_from_world = cam_from_world_;
  hit_scene.points_world = points_in_view_;
  hit_scene.depth = CurrentDepth();
  hit_scene.depth_camera = depth_camera_;
  absl::StatusOr<AnchorHit> hit = marrt::PlaceAnchor(ray_xy, hit_scene, options_.anchors);
  if (!hit.ok()) return hit.status();
  // Not metric: the map's unit is arbitrary, so its models are sized by the tap distance
  // (virtual_scene.h).
  const absl::Status set =
      scale_is_metric_ ? scene_.SetAnchor(anchor_id, hit->world_from_anchor, posed_sequence_)
                       : scene_.SetRelativeAnchor(anchor_id, hit->world_from_anchor, hit->distance, posed_sequence_);
  if (!set.ok()) return set;
  return hit;
}

}  // namespace marrt
