// Register, Inserter (thesis 4.5.3): renders the session's virtual models with OpenGL ES 3 on a
// headless EGL context, hides the fragments that lie behind the real scene (a depth map from
// DeEst, or ground truth in tests), composites the models over the camera frame and encodes
// the result as JPEG: the last step of the pipeline, whose output rate is the system's frame
// rate.
//
// Per frame: the models' screen bounding box is found from their boxes' corners (O(models));
// the models are rasterised into an RGBA8 + depth framebuffer of the frame's size (Lambert
// shading of per-vertex colours under a fixed light plus ambient, GL depth test among models),
// scissored to that region, and only the region is read back and blended; only the matching
// part of the real depth map is uploaded (as an R32F texture, nearest-sampled when the map is
// smaller than the frame). A fragment at camera depth z is discarded where the real depth d is
// known (finite, > 0) and z > d (1 + occlusion_tolerance). Models are opaque; the frame shows
// through wherever no model fragment survived. Cost: O(vertices + covered pixels) on the GPU (or
// llvmpipe), plus one frame copy and the JPEG encode (O(W H)) on the CPU. Identical inputs give
// bit-identical images and JPEG bytes.
//
// Matrices follow the internal convention of model_view.h (cam_from_model in OpenCV camera
// axes); the camera's distortion is ignored (frames are expected undistorted).
//
// Threading: an Inserter owns one EglContext. It is not thread-safe: one thread at a time. Each
// call makes the context current on the calling thread and releases it before returning, so
// calls may come from different threads in turn (e.g. a session's worker thread, which may
// change); use one Inserter per render thread to render concurrently.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "server/core/camera/camera_intrinsics.h"
#include "server/core/register/egl_context.h"
#include "server/core/register/mesh.h"

namespace marrt {

struct InserterOptions {
  int max_models = 64;
  int max_vertices_per_model = 1 << 20;
  int max_triangles_per_model = 1 << 21;
  int jpeg_quality = 90;              // 1..100, used by CompositeJpeg
  bool occlusion = true;              // hide model fragments behind the real depth
  double occlusion_tolerance = 0.02;  // relative depth margin, >= 0
  double ambient = 0.35;              // colour = vertex colour (ambient + diffuse max(n.l, 0))
  double diffuse = 0.65;
  // Towards the light, camera frame (OpenCV axes): from above-left, behind the camera.
  Eigen::Vector3d light_direction_cam = Eigen::Vector3d(-0.3, -0.6, -0.75);
  // Rasterise, read back and blend only the models' screen bounding box (same pixels, less work).
  bool scissor_to_models = true;

  absl::Status Check() const;
};

// One model to draw in a frame. cam_from_model includes the model's scale (GlModelView).
struct ModelDraw {
  std::string model_id;
  Eigen::Matrix4d cam_from_model = Eigen::Matrix4d::Identity();
};

// What a Composite call did and where its time went.
struct InsertReport {
  cv::Rect region;  // the rendered region of the frame; empty when nothing was drawn
  int models_drawn = 0;
  int models_outside = 0;     // skipped: entirely behind the near plane, beyond far or off screen
  int64_t upload_micros = 0;  // real depth region
  int64_t render_micros = 0;  // draw + read back
  int64_t blend_micros = 0;   // frame copy + models over it
  int64_t encode_micros = 0;  // JPEG (CompositeJpeg only)
};

class Inserter {
 public:
  // FailedPrecondition with EGL's reason when no context can be had.
  static absl::StatusOr<std::unique_ptr<Inserter>> Create(const CameraIntrinsics& camera,
                                                          const InserterOptions& options = {});
  ~Inserter();
  Inserter(const Inserter&) = delete;
  Inserter& operator=(const Inserter&) = delete;

  // Validates and uploads `mesh` (O(vertices + triangles)); replaces a model of the same id.
  absl::Status AddModel(const std::string& model_id, const Mesh& mesh);
  // NotFound when there is no such model.
  absl::Status RemoveModel(const std::string& model_id);
  bool HasModel(const std::string& model_id) const { return models_.count(model_id) > 0; }

  // `bgr`: CV_8UC3 frame of the camera's size. `real_depth`: empty (no occlusion) or CV_32F
  // camera z in the units of cam_from_model's translation, 0 / NaN / negative = unknown (never
  // occludes), at most the camera's size (smaller maps are sampled nearest, scaled). `near`,
  // `far`: clip planes in the same units. Errors name the field ("bgr", "real_depth", "near",
  // "draws[1].model_id", "draws[0].cam_from_model").
  absl::StatusOr<cv::Mat> Composite(const cv::Mat& bgr, const cv::Mat& real_depth, const std::vector<ModelDraw>& draws,
                                    double near, double far, InsertReport* report = nullptr);
  // Composite, then EncodeJpeg at options.jpeg_quality.
  absl::StatusOr<std::string> CompositeJpeg(const cv::Mat& bgr, const cv::Mat& real_depth,
                                            const std::vector<ModelDraw>& draws, double near, double far,
                                            InsertReport* report = nullptr);

  // GL_RENDERER, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)".
  std::string RendererName() const { return context_->Renderer(); }

 private:
  struct GpuModel {
    unsigned vao = 0, vbo = 0, ibo = 0;
    int index_count = 0;
    Eigen::Vector3d box_min = Eigen::Vector3d::Zero();  // model-frame bounding box
    Eigen::Vector3d box_max = Eigen::Vector3d::Zero();
  };

  Inserter() = default;
  absl::Status Init();
  absl::Status CheckInputs(const cv::Mat& bgr, const cv::Mat& real_depth, const std::vector<ModelDraw>& draws,
                           double near, double far) const;
  // The pixels a model can cover (empty when it cannot be seen).
  cv::Rect ScreenBounds(const GpuModel& model, const Eigen::Matrix4d& cam_from_model, double near, double far) const;
  // Uploads the part of `real_depth` that `region` samples; false when there is nothing to use.
  bool UploadRealDepth(const cv::Mat& real_depth, const cv::Rect& region);
  static void DeleteModel(GpuModel* model);

  std::unique_ptr<EglContext> context_;
  CameraIntrinsics camera_;
  InserterOptions options_;
  std::map<std::string, GpuModel> models_;

  // GL object names (GLuint); 0 = none.
  unsigned program_ = 0, fbo_ = 0, color_rb_ = 0, depth_rb_ = 0;
  unsigned real_depth_tex_ = 0;
  cv::Size real_depth_size_;  // of real_depth_tex_
  cv::Mat depth_staging_;     // CV_32F, the uploaded region with unknowns set to 0
  cv::Mat readback_;          // CV_8UC4, B G R A (the shader writes colour in BGR order)
};

}  // namespace marrt
