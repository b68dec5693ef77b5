// Rasterises a Scene (tools/synth/scene.h) with OpenGL ES 3 on a headless EglContext into an
// anti-aliased BGR image and a metric depth map, for an exact pinhole camera.
//
// Projection: GlProjectionFromIntrinsics (server/core/register/model_view.h, its internal
// convention): a camera point projecting to (u, v) = (fx x/z + cx, fy y/z + cy) lands at OpenCV's
// continuous pixel coordinate (u, v), pixel (i, j)'s centre at (i, j). Image row 0 is the top
// row; no flip is needed anywhere because the matrix maps v to GL's y.
//
// Anti-aliasing: supersampling by an odd factor S (default 3): the scene is drawn at S W x S H
// with trilinear (and, where offered, 8x anisotropic) mipmapped textures, then a resolve pass
// averages each S x S block (a box filter centred exactly on the pixel centre). Depth is z in
// the camera frame written by the fragment shader into an R32F attachment; the resolve takes
// the block's centre sample, which for odd S lies exactly on the pixel centre, so depth_m(j, i)
// is the exact z of the surface hit by the ray through pixel centre (i, j) (no averaging across
// depth edges). 0 where no surface.
//
// Cost: O(S^2 W H) fragments plus a fixed part (resolve, read back); a 640x480 frame takes
// 110-170 ms at S = 3 (~50 ms at S = 1) on llvmpipe with 2 busy cores.
// Not thread-safe; Render() makes the renderer's own context current on the calling thread.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "server/core/camera/camera_intrinsics.h"
#include "server/core/register/egl_context.h"
#include "server/core/util/rigid3.h"
#include "tools/synth/scene.h"

namespace marrt::synth {

struct GlRenderOptions {
  int supersample = 3;  // odd, 1..7: samples per pixel side
  double near_m = 0.1;  // clip planes, metres along the optical axis
  double far_m = 60.0;
  double max_anisotropy = 8.0;  // used only where GL_EXT_texture_filter_anisotropic is offered; 1 = off

  absl::Status Check() const;
};

struct RenderedView {
  cv::Mat bgr;      // CV_8UC3
  cv::Mat depth_m;  // CV_32F, z in the camera frame at each pixel centre, 0 where no surface
};

class GlSceneRenderer {
 public:
  // Uploads every quad's texture (each must be painted, CV_8UC3); the scene is not kept.
  // Distortion in `camera` is ignored (the renderer is a pure pinhole).
  static absl::StatusOr<std::unique_ptr<GlSceneRenderer>> Create(const Scene& scene, const CameraIntrinsics& camera,
                                                                 const GlRenderOptions& options = {});
  ~GlSceneRenderer();
  GlSceneRenderer(const GlSceneRenderer&) = delete;
  GlSceneRenderer& operator=(const GlSceneRenderer&) = delete;

  absl::StatusOr<RenderedView> Render(const Rigid3d& world_from_cam);

  // GL_RENDERER of the context, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)".
  std::string RendererName() const { return context_->Renderer(); }

 private:
  GlSceneRenderer() = default;
  absl::Status InitPrograms();
  absl::Status InitTargets();
  absl::Status UploadScene(const Scene& scene);

  std::unique_ptr<EglContext> context_;
  CameraIntrinsics camera_;
  GlRenderOptions options_;
  bool anisotropic_ = false;

  // GL object names (GLuint); 0 = none.
  unsigned scene_program_ = 0, resolve_program_ = 0;
  unsigned vao_ = 0, vbo_ = 0, empty_vao_ = 0;
  unsigned hi_fbo_ = 0, hi_color_ = 0, hi_depth_z_ = 0, hi_depth_buffer_ = 0;
  unsigned lo_fbo_ = 0, lo_color_ = 0, lo_depth_z_ = 0;
  std::vector<unsigned> textures_;  // one per quad, drawn as 6 vertices each
};

}  // namespace marrt::synth
