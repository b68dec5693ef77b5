// The open message -> SessionConfig: the tracker, estimator, pre-processor and depth options,
// the Register's outputs, anchors and models, and the metric scale reference (see the header).
#include "server/service/session_config_proto.h"

#include <cmath>

#include <algorithm>
#include <optional>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "server/core/register/mesh.h"
#include "server/core/register/virtual_scene.h"
#include "server/core/util/field_error.h"
#include "server/core/util/status_macros.h"
#include "server/service/response_proto.h"

namespace marrt {
namespace {

absl::Status NotServed(const std::string& field, const std::string& what) {
  return UnimplementedField(field, absl::StrCat(what, " is not served by this server yet"));
}

absl::Status ApplyTrackerOptions(const v1::TrackerOptions& in, PipelineOptions* out) {
  if (in.has_max_features())
    out->features.max_features = static_cast<int>(std::min<uint32_t>(in.max_features(), 1u << 20));
  if (in.has_min_feature_distance_px()) out->features.min_distance_px = in.min_feature_distance_px();
  if (in.has_min_init_parallax_px()) out->min_init_parallax_px = in.min_init_parallax_px();
  if (in.has_klt_window_px())
    out->matcher.window_px = static_cast<int>(std::min<uint32_t>(in.klt_window_px(), 1u << 20));
  if (in.has_klt_levels()) out->matcher.levels = static_cast<int>(std::min<uint32_t>(in.klt_levels(), 1u << 20));
  if (in.has_bundle_adjustment()) out->bundle_adjustment.enabled = in.bundle_adjustment();
  if (in.has_rotation_only_poses()) out->rotation_only_poses = in.rotation_only_poses();
  if (in.has_cull_points()) out->culling.enabled = in.cull_points();
  if (in.has_loop_closure()) out->loop_closer.enabled = in.loop_closure();
  if (in.has_anchored_tracks()) out->anchor.enabled = in.anchored_tracks();
  switch (in.detector()) {
    case v1::FEATURE_DETECTOR_UNSPECIFIED: break;
    case v1::FEATURE_DETECTOR_SHI_TOMASI: out->features.detector = FeatureDetector::kShiTomasi; break;
    case v1::FEATURE_DETECTOR_FAST: out->features.detector = FeatureDetector::kFast; break;
    case v1::FEATURE_DETECTOR_ORB: out->features.detector = FeatureDetector::kOrb; break;
    default: return InvalidField("open.options.tracker.detector", absl::StrCat("unknown detector ", in.detector()));
  }
  return absl::OkStatus();
}

absl::Status ApplyEstimatorOptions(const v1::EstimatorOptions& in, PipelineOptions* out) {
  const std::string p = "open.options.estimator";
  // One choice for both robust estimates of the session: two-view initialisation and PnP.
  for (RobustEstimationOptions* robust : {&out->initializer.robust, &out->pnp.robust}) {
    switch (in.scheme()) {
      case v1::ROBUST_SCHEME_UNSPECIFIED: break;
      case v1::ROBUST_SCHEME_RANSAC: robust->scheme = RobustScheme::kRansac; break;
      case v1::ROBUST_SCHEME_PREEMPTIVE_NISTER: robust->scheme = RobustScheme::kPreemptiveNister; break;
      case v1::ROBUST_SCHEME_BRUMA: robust->scheme = RobustScheme::kBruma; break;
      case v1::ROBUST_SCHEME_BREADTH_FIRST: robust->scheme = RobustScheme::kBreadthFirst; break;
      case v1::ROBUST_SCHEME_TIME_BUDGET: robust->scheme = RobustScheme::kTimeBudget; break;
      default: return InvalidField(p + ".scheme", "unknown scheme");
    }
    switch (in.sampler()) {
      case v1::SAMPLER_KIND_UNSPECIFIED: break;
      case v1::SAMPLER_KIND_UNIFORM: robust->sampler = SamplerChoice::kUniform; break;
      case v1::SAMPLER_KIND_VALEN: robust->sampler = SamplerChoice::kValen; break;
      case v1::SAMPLER_KIND_WEIGHTED:
        return NotServed(p + ".sampler", "weighted sampling (no match scores on tracks yet)");
      default: return InvalidField(p + ".sampler", "unknown sampler");
    }
    if (in.has_hypotheses()) robust->hypotheses = static_cast<int>(std::min<uint32_t>(in.hypotheses(), 1u << 20));
    if (in.has_block_size()) robust->block_size = static_cast<int>(std::min<uint32_t>(in.block_size(), 1u << 20));
    if (in.block_sizes_size() > 0) {
      robust->blocks.clear();
      for (uint32_t b : in.block_sizes()) robust->blocks.push_back(static_cast<int>(std::min<uint32_t>(b, 1u << 20)));
    }
    if (in.has_rejection_factor()) robust->rejection_factor = in.rejection_factor();
    if (in.has_time_budget_ms()) robust->time_budget_ms = in.time_budget_ms();
  }
  if (in.has_inlier_threshold_px()) {
    if (!std::isfinite(in.inlier_threshold_px()) || in.inlier_threshold_px() <= 0.0) {
      return InvalidField(p + ".inlier_threshold_px", "must be a positive number");
    }
    // Two-view Sampson bound; the PnP reprojection error is a distance in both axes: twice it.
    out->initializer.ransac_threshold_px = in.inlier_threshold_px();
    out->pnp.reprojection_px = 2.0 * in.inlier_threshold_px();
  }
  return absl::OkStatus();
}

absl::Status ApplyPreprocessOptions(const v1::PreprocessOptions& in, FramePreprocessorOptions* out) {
  const std::string p = "open.options.preprocess";
  if (in.has_undistort_frames()) out->undistort_frames = in.undistort_frames();
  if (in.equalize_histogram() && in.clahe())
    return InvalidField(p + ".clahe", "choose equalize_histogram or clahe, not both");
  if (in.equalize_histogram()) out->equalizer.method = EqualizationMethod::kGlobal;
  if (in.clahe()) out->equalizer.method = EqualizationMethod::kClahe;
  if (in.has_drop_blurred()) out->decimate = in.drop_blurred();
  if (in.has_detect_shot_boundaries()) out->detect_shot_boundaries = in.detect_shot_boundaries();
  switch (in.deinterlace()) {
    case v1::DEINTERLACE_METHOD_UNSPECIFIED: break;
    case v1::DEINTERLACE_METHOD_WEAVE: out->deinterlacer.method = DeinterlaceMethod::kWeave; break;
    case v1::DEINTERLACE_METHOD_BOB: out->deinterlacer.method = DeinterlaceMethod::kBob; break;
    case v1::DEINTERLACE_METHOD_LINEAR_BLEND: out->deinterlacer.method = DeinterlaceMethod::kLinearBlend; break;
    case v1::DEINTERLACE_METHOD_MOTION_ADAPTIVE: out->deinterlacer.method = DeinterlaceMethod::kMotionAdaptive; break;
    default: return InvalidField(p + ".deinterlace", "unknown method");
  }
  return absl::OkStatus();
}

absl::StatusOr<Mesh> MeshFromProto(const v1::VirtualModel& model, const std::string& field) {
  switch (model.source_case()) {
    case v1::VirtualModel::kPrimitive:
      switch (model.primitive()) {
        case v1::PRIMITIVE_AXES: return MakeAxes(1.0);
        case v1::PRIMITIVE_CUBE: return MakeCube(1.0);
        case v1::PRIMITIVE_GRID: return MakeGrid(1.0, 10);
        default: return InvalidField(field + ".primitive", "must be AXES, CUBE or GRID");
      }
    case v1::VirtualModel::kMeshData: {
      absl::StatusOr<Mesh> mesh = absl::UnknownError("unparsed");
      switch (model.mesh_format()) {
        case v1::MESH_FORMAT_OBJ: mesh = ParseObj(model.mesh_data()); break;
        case v1::MESH_FORMAT_PLY: mesh = ParsePly(model.mesh_data()); break;
        default: return InvalidField(field + ".mesh_format", "must be OBJ or PLY for mesh_data");
      }
      if (!mesh.ok() && ErrorField(mesh.status()).empty()) {
        return InvalidField(field + ".mesh_data", std::string(mesh.status().message()));
      }
      if (!mesh.ok()) return PrefixField(mesh.status(), field);
      return mesh;
    }
    default: return InvalidField(field + ".source", "give a `primitive` or `mesh_data`");
  }
}

absl::Status ApplyDepthOptions(const v1::DepthOptions& in, DepthMapperOptions* out) {
  if (in.has_working_width()) {
    out->estimator.working_width = static_cast<int>(std::min<uint32_t>(in.working_width(), 1u << 16));
  }
  if (in.has_every_n_keyframes()) {
    out->every_n_keyframes = static_cast<int>(std::min<uint32_t>(in.every_n_keyframes(), 1u << 20));
  }
  if (in.has_num_disparities()) {
    out->estimator.num_disparities = static_cast<int>(std::min<uint32_t>(in.num_disparities(), 1u << 12));
  }
  switch (in.matcher()) {
    case v1::DEPTH_MATCHER_UNSPECIFIED: break;
    case v1::DEPTH_MATCHER_SGBM_3WAY: out->estimator.matcher = "sgbm_3way"; break;
    case v1::DEPTH_MATCHER_SGBM: out->estimator.matcher = "sgbm"; break;
    case v1::DEPTH_MATCHER_BM: out->estimator.matcher = "bm"; break;
    default: return InvalidField("open.options.depth.matcher", absl::StrCat("unknown matcher ", in.matcher()));
  }
  // The wire's fields carry the estimator's names (working_width, num_disparities, matcher).
  MARRT_RETURN_IF_ERROR(PrefixField(out->estimator.Check(), "open.options.depth"));
  return PrefixField(out->Check(), "open.options.depth");
}

// Outputs, anchors and models: the Register's part of the open message.
absl::Status ApplyRegisterRequest(const v1::SessionOpen& open, const OpenLimits& limits, SessionConfig* config) {
  MARRT_RETURN_IF_ERROR(ApplyDepthOptions(open.options().depth(), &config->register_options.depth));
  const v1::OutputSpec& outputs = open.outputs();
  config->outputs.depth = outputs.depth().enabled();
  config->outputs.depth_every = static_cast<int>(std::clamp<uint32_t>(outputs.depth().every_n_frames(), 1u, 1u << 20));
  switch (outputs.depth_encoding()) {
    case v1::DEPTH_ENCODING_UNSPECIFIED:
    case v1::DEPTH_ENCODING_PNG16_MM: config->outputs.depth_encoding = DepthEncoding::kPng16Mm; break;
    case v1::DEPTH_ENCODING_FLOAT32_M: config->outputs.depth_encoding = DepthEncoding::kFloat32; break;
    default:
      return InvalidField("open.outputs.depth_encoding", absl::StrCat("unknown encoding ", outputs.depth_encoding()));
  }
  if (outputs.map().enabled()) {
    MapDeltaOptions map;
    if (outputs.map().every_n_frames() > 0) {
      map.every_n_frames = static_cast<int>(std::min<uint32_t>(outputs.map().every_n_frames(), 1u << 20));
    }
    config->map_output = map;
  }
  config->outputs.composite = outputs.composite().enabled();
  config->outputs.composite_every =
      static_cast<int>(std::clamp<uint32_t>(outputs.composite().every_n_frames(), 1u, 1u << 20));
  if (outputs.composite_jpeg_quality() > 100) {
    return InvalidField("open.outputs.composite_jpeg_quality", "must be 1..100 (0: 90)");
  }
  if (outputs.composite_jpeg_quality() > 0) {
    config->register_options.inserter.jpeg_quality = static_cast<int>(outputs.composite_jpeg_quality());
  }
  for (int i = 0; i < open.anchors_size(); ++i) {
    const std::string field = absl::StrCat("open.anchors[", i, "]");
    const v1::Anchor& anchor = open.anchors(i);
    if (anchor.anchor_id().empty()) return InvalidField(field + ".anchor_id", "is empty");
    MARRT_ASSIGN_OR_RETURN(const Rigid3d world_from_anchor,
                           FromProto(anchor.world_from_anchor(), field + ".world_from_anchor"));
    config->anchors.emplace_back(anchor.anchor_id(), world_from_anchor);
  }
  const int max_models = std::min(config->register_options.inserter.max_models, limits.max_models);
  if (open.models_size() > max_models) {
    return FieldError(
        absl::StatusCode::kResourceExhausted, "open.models",
        absl::StrCat(open.models_size(), " models, above the server's limit of ", max_models, " (--max-models)"));
  }
  int64_t mesh_bytes = 0;
  for (const v1::VirtualModel& model : open.models()) mesh_bytes += static_cast<int64_t>(model.mesh_data().size());
  if (mesh_bytes > limits.max_mesh_bytes) {
    return FieldError(absl::StatusCode::kResourceExhausted, "open.models",
                      absl::StrCat("mesh_data of ", mesh_bytes, " bytes in all, above the server's limit of ",
                                   limits.max_mesh_bytes, " bytes (--max-mesh-mb)"));
  }
  for (int i = 0; i < open.models_size(); ++i) {
    const std::string field = absl::StrCat("open.models[", i, "]");
    const v1::VirtualModel& model = open.models(i);
    RegisterModel out;
    out.placement.model_id = model.model_id();
    out.placement.anchor_id = model.anchor_id();
    out.placement.scale = model.scale() == 0.0 ? 1.0 : model.scale();
    if (model.has_anchor_from_model()) {
      MARRT_ASSIGN_OR_RETURN(out.placement.anchor_from_model,
                             FromProto(model.anchor_from_model(), field + ".anchor_from_model"));
    }
    MARRT_ASSIGN_OR_RETURN(out.mesh, MeshFromProto(model, field));
    config->models.push_back(std::move(out));
  }
  // Ids, anchor references and scales are judged where the scene is built.
  VirtualScene scene;
  for (size_t i = 0; i < config->anchors.size(); ++i) {
    MARRT_RETURN_IF_ERROR(PrefixField(scene.SetAnchor(config->anchors[i].first, config->anchors[i].second),
                                      absl::StrCat("open.anchors[", i, "]")));
  }
  for (size_t i = 0; i < config->models.size(); ++i) {
    MARRT_RETURN_IF_ERROR(
        PrefixField(scene.AddModel(config->models[i].placement), absl::StrCat("open.models[", i, "]")));
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<ScaleReference> ScaleReferenceFromProto(const v1::ScaleReference& in, const CameraIntrinsics& camera,
                                                       absl::string_view prefix) {
  ScaleReference reference;
  switch (in.kind_case()) {
    case v1::ScaleReference::kChessboard:
      reference.kind = ChessboardScaleReference{static_cast<int>(std::min<uint32_t>(in.chessboard().columns(), 1000)),
                                                static_cast<int>(std::min<uint32_t>(in.chessboard().rows(), 1000)),
                                                in.chessboard().square_size_m()};
      break;
    case v1::ScaleReference::kKnownDistance: {
      const v1::KnownDistance& k = in.known_distance();
      reference.kind = KnownDistanceReference{{k.u1(), k.v1()}, {k.u2(), k.v2()}, k.distance_m()};
      break;
    }
    case v1::ScaleReference::kCameraHeight:
      reference.kind = CameraHeightReference{in.camera_height().height_m()};
      break;
    default: return InvalidField(prefix, "must hold `chessboard`, `known_distance` or `camera_height`");
  }
  if (absl::Status s = reference.Check(camera.width, camera.height); !s.ok()) return PrefixField(s, prefix);
  return reference;
}

absl::Status ApplyPipelineOptions(const v1::PipelineOptions& in, PipelineOptions* out) {
  MARRT_RETURN_IF_ERROR(ApplyTrackerOptions(in.tracker(), out));
  MARRT_RETURN_IF_ERROR(ApplyEstimatorOptions(in.estimator(), out));
  MARRT_RETURN_IF_ERROR(ApplyPreprocessOptions(in.preprocess(), &out->preprocess));
  if (in.has_seed()) out->seed = in.seed();
  return absl::OkStatus();
}

absl::Status OpenLimits::Check() const {
  MARRT_RETURN_IF_ERROR(image.Check());
  if (max_models < 0) return absl::InvalidArgumentError(absl::StrCat("--max-models must be >= 0, got ", max_models));
  if (max_mesh_bytes < 0) return absl::InvalidArgumentError("--max-mesh-mb must be >= 0");
  if (max_frame_bytes < 1) return absl::InvalidArgumentError("--max-frame-mb must be >= 1");
  return absl::OkStatus();
}

absl::Status CheckIdName(absl::string_view field, absl::string_view id) {
  // Ids are names: they go into logs (the JSON log's fields) and metrics, so no spaces or quotes.
  if (id.size() > kMaxIdNameBytes) {
    return InvalidField(field, absl::StrCat("is longer than ", kMaxIdNameBytes, " characters"));
  }
  for (char c : id) {
    if (!absl::ascii_isalnum(static_cast<unsigned char>(c)) && c != '.' && c != '_' && c != ':' && c != '-') {
      return InvalidField(field, "may hold only letters, digits and . _ : -");
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<SessionConfig> SessionConfigFromProto(const v1::SessionOpen& open, const PipelineOptions& defaults,
                                                     const CalibrationStore& calibrations, const OpenLimits& limits) {
  SessionConfig config;
  switch (open.join_mode()) {
    case v1::JOIN_MODE_UNSPECIFIED:
    case v1::JOIN_MODE_CREATE_OR_JOIN:
    case v1::JOIN_MODE_CREATE:
    case v1::JOIN_MODE_JOIN: break;
    default: return InvalidField("open.join_mode", absl::StrCat("unknown join mode ", open.join_mode()));
  }
  config.session_id = open.session_id();
  config.camera_id = open.camera_id().empty() ? "cam0" : open.camera_id();
  MARRT_RETURN_IF_ERROR(CheckIdName("open.session_id", config.session_id));
  MARRT_RETURN_IF_ERROR(CheckIdName("open.camera_id", config.camera_id));

  if (!open.calibration_name().empty()) {
    if (open.has_camera())
      return InvalidField("open.calibration_name", "give either `camera` or `calibration_name`, not both");
    const std::optional<CameraIntrinsics> stored = calibrations.Get(open.calibration_name());
    if (!stored) {
      return InvalidField("open.calibration_name",
                          absl::StrCat("no calibration is stored under '", open.calibration_name(),
                                       "' (Calibrate with store_as first)"));
    }
    config.intrinsics = *stored;
  } else {
    if (!open.has_camera()) return InvalidField("open.camera", "is required (intrinsics and image size)");
    const v1::CameraModel& cam = open.camera();
    if (cam.distortion_model() != v1::DISTORTION_MODEL_UNSPECIFIED &&
        cam.distortion_model() != v1::DISTORTION_MODEL_RADIAL_TANGENTIAL) {
      return InvalidField("open.camera.distortion_model",
                          absl::StrCat("unknown distortion model ", cam.distortion_model()));
    }
    config.intrinsics.width = static_cast<int>(std::min<uint32_t>(cam.width(), 1u << 20));
    config.intrinsics.height = static_cast<int>(std::min<uint32_t>(cam.height(), 1u << 20));
    config.intrinsics.fx = cam.fx();
    config.intrinsics.fy = cam.fy();
    config.intrinsics.cx = cam.cx();
    config.intrinsics.cy = cam.cy();
    config.intrinsics.distortion.assign(cam.distortion().begin(), cam.distortion().end());
    config.intrinsics.readout_s = cam.readout_s();
    MARRT_RETURN_IF_ERROR(PrefixField(config.intrinsics.Check(), "open"));
  }
  // Before anything sized by the camera (the rectifier's maps, the pyramids) is allocated.
  if (config.intrinsics.width > limits.image.max_width || config.intrinsics.height > limits.image.max_height) {
    const std::string field = open.has_camera() ? "open.camera.width" : "open.calibration_name";
    return FieldError(absl::StatusCode::kResourceExhausted, field,
                      absl::StrCat("a ", config.intrinsics.width, "x", config.intrinsics.height,
                                   " camera is above the server's limit of ", limits.image.max_width, "x",
                                   limits.image.max_height, " (--max-width, --max-height)"));
  }

  config.send_features = open.outputs().features();
  MARRT_RETURN_IF_ERROR(ApplyRegisterRequest(open, limits, &config));

  config.pipeline = defaults;
  MARRT_RETURN_IF_ERROR(ApplyPipelineOptions(open.options(), &config.pipeline));
  if (open.has_scale_reference()) {
    MARRT_ASSIGN_OR_RETURN(config.pipeline.scale_reference,
                           ScaleReferenceFromProto(open.scale_reference(), config.intrinsics, "open.scale_reference"));
  }
  MARRT_RETURN_IF_ERROR(PrefixField(config.pipeline.Check(), "open.options"));
  return config;
}

}  // namespace marrt
