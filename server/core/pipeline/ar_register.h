// The session's Register (thesis 4.5, chapter 5.5): what turns the tracker's pose into
// augmented reality, frame by frame, after the TrackingPipeline:
//   deest        DeEst off the tracking thread (depth_mapper.h): a depth map per keyframe (only in
//                sessions that ask for depth or composites or carry models)
//   depth        the newest keyframe depth carried into this frame's view
//                (register/depth_reprojector.h), sent as PNG16 / float32 when asked
//   movic        MoViC: per model world_from_model (anchor · model · scale), its model-view
//                (cam_from_world · world_from_model) and the projection from K, near and far, in
//                standard OpenGL conventions (register/model_view.h)
//   insert       the Inserter (register/inserter.h): models drawn over the frame, hidden behind
//                the real depth, JPEG-encoded
// and the hit test that places anchors (register/anchor_placer.h) on the last posed frame.
// near / far are fractions of the scene's median depth (map points in view), so they follow
// the map's unit.
//
// Not thread-safe: one session's worker thread. The Inserter's EGL context is made current on
// that thread for each frame.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "server/core/camera/camera_intrinsics.h"
#include "server/core/pipeline/depth_mapper.h"
#include "server/core/pipeline/tracking_pipeline.h"
#include "server/core/register/anchor_placer.h"
#include "server/core/register/depth_codec.h"
#include "server/core/register/inserter.h"
#include "server/core/register/mesh.h"
#include "server/core/register/virtual_scene.h"
#include "server/core/util/timing.h"

namespace marrt {

struct RegisterOptions {
  DepthMapperOptions depth;
  AnchorPlacerOptions anchors;
  InserterOptions inserter;
  double near_fraction = 0.02;  // clip planes as fractions of the scene's median depth
  double far_fraction = 100.0;

  absl::Status Check() const;
};

// What the client asked for (rates: every n-th frame that has it).
struct RegisterOutputs {
  bool depth = false;
  int depth_every = 1;
  DepthEncoding depth_encoding = DepthEncoding::kPng16Mm;
  bool composite = false;
  int composite_every = 1;
};

struct RegisterModel {
  VirtualModelPlacement placement;
  Mesh mesh;
};

struct ModelViewOutput {
  std::string model_id;
  std::array<float, 16> model_view;  // column-major, standard OpenGL camera (looks down -z, y up)
  std::array<float, 16> projection;
};

struct RegisterReport {
  std::vector<ModelViewOutput> model_views;
  std::optional<std::string> depth;  // encoded per RegisterOutputs::depth_encoding
  int depth_width = 0, depth_height = 0;
  std::optional<std::string> composite_jpeg;
  std::string note;  // depth keyframes: the pair or why there is none
  StageTimings timings;
};

class ArRegister {
 public:
  // FailedPrecondition (EGL's reason) when composites are asked for and no EGL context can be
  // had; InvalidArgument naming the field for bad models or anchors ("models[1].anchor_id").
  static absl::StatusOr<std::unique_ptr<ArRegister>> Create(const CameraIntrinsics& camera,
                                                            const RegisterOptions& options,
                                                            const RegisterOutputs& outputs,
                                                            const std::vector<std::pair<std::string, Rigid3d>>& anchors,
                                                            const std::vector<RegisterModel>& models);

  // `bgr`: the frame in colour (needed for composites only; may be empty otherwise); `gray`:
  // what the tracker saw; `points_in_view`: the map points tracked in it (TrackingPipeline).
  RegisterReport Process(const cv::Mat& bgr, const cv::Mat& gray, const FrameReport& report,
                         const std::vector<Eigen::Vector3d>& points_in_view);

  // Places (or moves) `anchor_id` where the ray through `ray_xy` (normalised undistorted
  // coordinates of the last posed frame) meets the scene. FailedPrecondition before any pose.
  // In a map that is not metric the anchor's models are sized relative to the hit's distance
  // (virtual_scene.h); in a metric one, in metres.
  absl::StatusOr<AnchorHit> PlaceAnchor(const std::string& anchor_id, const Eigen::Vector2d& ray_xy);

  // A new world frame (reset): depth and the last pose are dropped; anchors stay.
  void Reset();
  // The map's lengths were multiplied by `factor` (SCal, when applied outside Process; a
  // rescale during a frame comes with its FrameReport): depth and anchors follow.
  void Rescale(double factor);

  const VirtualScene& scene() const { return scene_; }

 private:
  ArRegister(const CameraIntrinsics& camera, const RegisterOptions& options, const RegisterOutputs& outputs);
  // The newest depth keyframe in the view of the last posed frame, at the depth camera's size.
  const cv::Mat& CurrentDepth();

  const CameraIntrinsics camera_;
  const RegisterOptions options_;
  const RegisterOutputs outputs_;
  CameraIntrinsics depth_camera_;
  DepthMapper mapper_;
  VirtualScene scene_;
  std::unique_ptr<Inserter> inserter_;  // null unless composites are asked for
  bool map_depth_ = false;              // DeEst runs only when depth, composites or models need it

  uint64_t frames_ = 0;
  bool posed_ = false;            // the last frame had a pose
  uint64_t posed_sequence_ = 0;   // that frame's FrameReport::sequence (where anchors are placed)
  bool scale_is_metric_ = false;  // the last frame's map is metric: taps size their models in metres
  Rigid3d cam_from_world_;
  std::vector<Eigen::Vector3d> points_in_view_;
  double median_depth_ = 0.0;
  std::optional<cv::Mat> current_depth_;  // computed once per frame, on demand
};

}  // namespace marrt
