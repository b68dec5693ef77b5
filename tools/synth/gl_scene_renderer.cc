#include "tools/synth/gl_scene_renderer.h"

#include <GLES3/gl3.h>
// gl2ext.h needs gl3.h's types first.
#include <GLES2/gl2ext.h>

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "server/core/register/gl_util.h"
#include "server/core/register/model_view.h"
#include "server/core/util/field_error.h"
#include "server/core/util/status_macros.h"

namespace marrt::synth {
namespace {

constexpr char kSceneVertexShader[] = R"(#version 300 es
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec2 a_uv;
uniform mat4 u_cam_from_world;
uniform mat4 u_clip_from_cam;
out vec2 v_uv;
out float v_z;
void main() {
  vec4 p_cam = u_cam_from_world * vec4(a_position, 1.0);
  v_uv = a_uv;
  v_z = p_cam.z;
  gl_Position = u_clip_from_cam * p_cam;
}
)";

constexpr char kSceneFragmentShader[] = R"(#version 300 es
precision highp float;
uniform sampler2D u_texture;
in vec2 v_uv;
in float v_z;
layout(location = 0) out vec4 o_color;
layout(location = 1) out vec4 o_z;
void main() {
  o_color = vec4(texture(u_texture, v_uv).rgb, 1.0);
  o_z = vec4(v_z, 0.0, 0.0, 1.0);
}
)";

// One triangle covering the viewport, no vertex data.
constexpr char kResolveVertexShader[] = R"(#version 300 es
void main() {
  vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
  gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
}
)";

// Box filter over each factor x factor block for colour; the block's centre sample for z.
constexpr char kResolveFragmentShader[] = R"(#version 300 es
precision highp float;
precision highp int;
uniform highp sampler2D u_color;
uniform highp sampler2D u_z;
uniform int u_factor;
layout(location = 0) out vec4 o_color;
layout(location = 1) out vec4 o_z;
void main() {
  ivec2 base = ivec2(gl_FragCoord.xy) * u_factor;
  vec4 sum = vec4(0.0);
  for (int dy = 0; dy < u_factor; ++dy) {
    for (int dx = 0; dx < u_factor; ++dx) sum += texelFetch(u_color, base + ivec2(dx, dy), 0);
  }
  o_color = sum / float(u_factor * u_factor);
  int h = u_factor / 2;
  o_z = vec4(texelFetch(u_z, base + ivec2(h, h), 0).r, 0.0, 0.0, 1.0);
}
)";

}  // namespace

absl::Status GlRenderOptions::Check() const {
  if (supersample < 1 || supersample > 7 || supersample % 2 == 0) {
    return InvalidField(
        "supersample",
        absl::StrCat("must be odd and in [1, 7] (odd puts a sample on each pixel centre), got ", supersample));
  }
  if (!(near_m > 0.0) || !std::isfinite(near_m)) {
    return InvalidField("near_m", absl::StrCat("must be positive, got ", near_m));
  }
  if (!(far_m > near_m) || !std::isfinite(far_m)) {
    return InvalidField("far_m", absl::StrCat("must be finite and exceed near_m, got ", far_m));
  }
  if (!(max_anisotropy >= 1.0)) {
    return InvalidField("max_anisotropy", absl::StrCat("must be >= 1, got ", max_anisotropy));
  }
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<GlSceneRenderer>> GlSceneRenderer::Create(const Scene& scene,
                                                                         const CameraIntrinsics& camera,
                                                                         const GlRenderOptions& options) {
  MARRT_RETURN_IF_ERROR(options.Check());
  MARRT_RETURN_IF_ERROR(camera.Check());
  std::unique_ptr<GlSceneRenderer> r(new GlSceneRenderer());
  r->camera_ = camera;
  r->options_ = options;
  MARRT_ASSIGN_OR_RETURN(r->context_, EglContext::Create());
  if (!r->context_->HasGlExtension("GL_EXT_color_buffer_float")) {
    return absl::FailedPreconditionError(absl::StrCat("the GL renderer '", r->context_->Renderer(),
                                                      "' lacks GL_EXT_color_buffer_float (needed for metric depth)"));
  }
  r->anisotropic_ = options.max_anisotropy > 1.0 && r->context_->HasGlExtension("GL_EXT_texture_filter_anisotropic");
  while (glGetError() != GL_NO_ERROR) {
  }
  glDisable(GL_DITHER);  // dithering would make the 8-bit resolve depend on the pixel position
  MARRT_RETURN_IF_ERROR(r->InitPrograms());
  MARRT_RETURN_IF_ERROR(r->InitTargets());
  MARRT_RETURN_IF_ERROR(r->UploadScene(scene));
  // Leave no thread holding the context: Render() makes it current wherever it is called.
  MARRT_RETURN_IF_ERROR(r->context_->Release());
  return r;
}

absl::Status GlSceneRenderer::InitPrograms() {
  MARRT_ASSIGN_OR_RETURN(scene_program_, LinkGlProgram(kSceneVertexShader, kSceneFragmentShader, "scene shader"));
  MARRT_ASSIGN_OR_RETURN(resolve_program_,
                         LinkGlProgram(kResolveVertexShader, kResolveFragmentShader, "resolve shader"));
  glGenVertexArrays(1, &empty_vao_);
  return GlCheck("shader setup");
}

absl::Status GlSceneRenderer::InitTargets() {
  const int s = options_.supersample;
  const int hi_w = camera_.width * s, hi_h = camera_.height * s;
  GLint max_texture = 0, max_renderbuffer = 0, max_viewport[2] = {0, 0};
  glGetIntegerv(GL_MAX_TEXTURE_SIZE, &max_texture);
  glGetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &max_renderbuffer);
  glGetIntegerv(GL_MAX_VIEWPORT_DIMS, max_viewport);
  const int limit = std::min({max_texture, max_renderbuffer, max_viewport[0], max_viewport[1]});
  if (hi_w > limit || hi_h > limit) {
    return absl::InvalidArgumentError(absl::StrCat("width/height x supersample = ", hi_w, "x", hi_h,
                                                   " exceeds the GL limit of ", limit, " on '", context_->Renderer(),
                                                   "'; lower the size or the supersampling"));
  }
  const GLenum draw_buffers[2] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1};

  hi_color_ = GlSingleLevelTexture(GL_RGBA8, hi_w, hi_h);
  hi_depth_z_ = GlSingleLevelTexture(GL_R32F, hi_w, hi_h);
  hi_depth_buffer_ = GlRenderbuffer(GL_DEPTH_COMPONENT32F, hi_w, hi_h);
  glGenFramebuffers(1, &hi_fbo_);
  glBindFramebuffer(GL_FRAMEBUFFER, hi_fbo_);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, hi_color_, 0);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT1, GL_TEXTURE_2D, hi_depth_z_, 0);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, hi_depth_buffer_);
  glDrawBuffers(2, draw_buffers);
  MARRT_RETURN_IF_ERROR(GlFramebufferComplete("supersampled"));

  lo_color_ = GlRenderbuffer(GL_RGBA8, camera_.width, camera_.height);
  lo_depth_z_ = GlRenderbuffer(GL_R32F, camera_.width, camera_.height);
  glGenFramebuffers(1, &lo_fbo_);
  glBindFramebuffer(GL_FRAMEBUFFER, lo_fbo_);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, lo_color_);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT1, GL_RENDERBUFFER, lo_depth_z_);
  glDrawBuffers(2, draw_buffers);
  MARRT_RETURN_IF_ERROR(GlFramebufferComplete("resolve"));
  return GlCheck("render target setup");
}

absl::Status GlSceneRenderer::UploadScene(const Scene& scene) {
  // Six vertices (x y z u v) a quad, quads in scene order.
  std::vector<float> vertices;
  vertices.reserve(scene.quads.size() * 6 * 5);
  constexpr double kCorners[6][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 0}, {1, 1}, {0, 1}};
  for (const SceneQuad& q : scene.quads) {
    for (const auto& ab : kCorners) {
      const Eigen::Vector3d p = q.origin + ab[0] * q.u_edge + ab[1] * q.v_edge;
      vertices.insert(vertices.end(), {float(p.x()), float(p.y()), float(p.z()), float(ab[0]), float(ab[1])});
    }
  }
  glGenVertexArrays(1, &vao_);
  glBindVertexArray(vao_);
  glGenBuffers(1, &vbo_);
  glBindBuffer(GL_ARRAY_BUFFER, vbo_);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(vertices.size() * sizeof(float)), vertices.data(),
               GL_STATIC_DRAW);
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 5 * sizeof(float), nullptr);
  glEnableVertexAttribArray(1);
  // GL takes a buffer offset as a pointer.
  glVertexAttribPointer(1, 2, GL_FLOAT, GL_FALSE, 5 * sizeof(float),
                        reinterpret_cast<void*>(3 * sizeof(float)));  // NOLINT(performance-no-int-to-ptr)
  glBindVertexArray(0);

  GLint max_texture = 0;
  glGetIntegerv(GL_MAX_TEXTURE_SIZE, &max_texture);
  GLfloat max_aniso = 1.0f;
  if (anisotropic_) glGetFloatv(GL_MAX_TEXTURE_MAX_ANISOTROPY_EXT, &max_aniso);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  textures_.assign(scene.quads.size(), 0);
  glGenTextures(static_cast<GLsizei>(textures_.size()), textures_.data());
  cv::Mat rgba;
  for (size_t i = 0; i < scene.quads.size(); ++i) {
    const cv::Mat& tex = scene.quads[i].texture;
    if (tex.empty() || tex.type() != CV_8UC3) {
      return absl::InvalidArgumentError(absl::StrCat("scene quad ", i, " has no CV_8UC3 texture"));
    }
    if (tex.cols > max_texture || tex.rows > max_texture) {
      return absl::InvalidArgumentError(absl::StrCat("scene quad ", i, " texture ", tex.cols, "x", tex.rows,
                                                     " exceeds GL_MAX_TEXTURE_SIZE ", max_texture));
    }
    cv::cvtColor(tex, rgba, cv::COLOR_BGR2RGBA);
    const int levels = 1 + static_cast<int>(std::floor(std::log2(std::max(tex.cols, tex.rows))));
    glBindTexture(GL_TEXTURE_2D, textures_[i]);
    glTexStorage2D(GL_TEXTURE_2D, levels, GL_RGBA8, tex.cols, tex.rows);
    glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, tex.cols, tex.rows, GL_RGBA, GL_UNSIGNED_BYTE, rgba.data);
    glGenerateMipmap(GL_TEXTURE_2D);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    if (anisotropic_) {
      glTexParameterf(GL_TEXTURE_2D, GL_TEXTURE_MAX_ANISOTROPY_EXT,
                      std::min(max_aniso, static_cast<GLfloat>(options_.max_anisotropy)));
    }
  }
  return GlCheck("scene upload");
}

GlSceneRenderer::~GlSceneRenderer() {
  if (context_ == nullptr || !context_->MakeCurrent().ok()) return;  // the context's end frees all
  if (!textures_.empty()) glDeleteTextures(static_cast<GLsizei>(textures_.size()), textures_.data());
  const GLuint textures[] = {hi_color_, hi_depth_z_};
  glDeleteTextures(2, textures);
  const GLuint renderbuffers[] = {hi_depth_buffer_, lo_color_, lo_depth_z_};
  glDeleteRenderbuffers(3, renderbuffers);
  const GLuint framebuffers[] = {hi_fbo_, lo_fbo_};
  glDeleteFramebuffers(2, framebuffers);
  glDeleteBuffers(1, &vbo_);
  const GLuint vaos[] = {vao_, empty_vao_};
  glDeleteVertexArrays(2, vaos);
  glDeleteProgram(scene_program_);
  glDeleteProgram(resolve_program_);
}

absl::StatusOr<RenderedView> GlSceneRenderer::Render(const Rigid3d& world_from_cam) {
  MARRT_RETURN_IF_ERROR(context_->MakeCurrent());
  const int w = camera_.width, h = camera_.height, s = options_.supersample;
  const Eigen::Matrix4f cam_from_world = world_from_cam.Inverse().Matrix4().cast<float>();
  const Eigen::Matrix4f clip_from_cam =
      GlProjectionFromIntrinsics(camera_, options_.near_m, options_.far_m).cast<float>();

  // Pass 1: the scene at s x resolution, colour and camera z.
  glBindFramebuffer(GL_FRAMEBUFFER, hi_fbo_);
  glViewport(0, 0, w * s, h * s);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  const GLfloat zero[4] = {0, 0, 0, 0};
  const GLfloat far_depth = 1.0f;
  glClearBufferfv(GL_COLOR, 0, zero);
  glClearBufferfv(GL_COLOR, 1, zero);
  glClearBufferfv(GL_DEPTH, 0, &far_depth);
  glUseProgram(scene_program_);
  glUniformMatrix4fv(glGetUniformLocation(scene_program_, "u_cam_from_world"), 1, GL_FALSE, cam_from_world.data());
  glUniformMatrix4fv(glGetUniformLocation(scene_program_, "u_clip_from_cam"), 1, GL_FALSE, clip_from_cam.data());
  glUniform1i(glGetUniformLocation(scene_program_, "u_texture"), 0);
  glActiveTexture(GL_TEXTURE0);
  glBindVertexArray(vao_);
  for (size_t i = 0; i < textures_.size(); ++i) {
    glBindTexture(GL_TEXTURE_2D, textures_[i]);
    glDrawArrays(GL_TRIANGLES, static_cast<GLint>(6 * i), 6);
  }
  MARRT_RETURN_IF_ERROR(GlCheck("scene pass"));

  // Pass 2: box-filter colour, centre-sample z, at output resolution.
  glBindFramebuffer(GL_FRAMEBUFFER, lo_fbo_);
  glViewport(0, 0, w, h);
  glDisable(GL_DEPTH_TEST);
  glUseProgram(resolve_program_);
  glUniform1i(glGetUniformLocation(resolve_program_, "u_color"), 0);
  glUniform1i(glGetUniformLocation(resolve_program_, "u_z"), 1);
  glUniform1i(glGetUniformLocation(resolve_program_, "u_factor"), s);
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_2D, hi_color_);
  glActiveTexture(GL_TEXTURE1);
  glBindTexture(GL_TEXTURE_2D, hi_depth_z_);
  glBindVertexArray(empty_vao_);
  glDrawArrays(GL_TRIANGLES, 0, 3);
  glActiveTexture(GL_TEXTURE0);
  MARRT_RETURN_IF_ERROR(GlCheck("resolve pass"));

  // Read back; row 0 of GL's framebuffer is image row 0 (see server/core/register/model_view.h).
  cv::Mat rgba(h, w, CV_8UC4), z4(h, w, CV_32FC4);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadBuffer(GL_COLOR_ATTACHMENT0);
  glReadPixels(0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, rgba.data);
  glReadBuffer(GL_COLOR_ATTACHMENT1);
  glReadPixels(0, 0, w, h, GL_RGBA, GL_FLOAT, z4.data);
  glReadBuffer(GL_COLOR_ATTACHMENT0);
  MARRT_RETURN_IF_ERROR(GlCheck("read back"));

  RenderedView view;
  cv::cvtColor(rgba, view.bgr, cv::COLOR_RGBA2BGR);
  cv::extractChannel(z4, view.depth_m, 0);
  MARRT_RETURN_IF_ERROR(context_->Release());
  return view;
}

}  // namespace marrt::synth
