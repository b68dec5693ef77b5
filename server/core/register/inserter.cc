#include "server/core/register/inserter.h"

#include <GLES3/gl3.h>

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "server/core/register/gl_util.h"
#include "server/core/register/jpeg_encoder.h"
#include "server/core/register/model_view.h"
#include "server/core/util/field_error.h"
#include "server/core/util/status_macros.h"
#include "server/core/util/timing.h"

namespace marrt {
namespace {

constexpr char kVertexShader[] = R"(#version 300 es
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec3 a_color;
uniform mat4 u_cam_from_model;
uniform mat3 u_normal_cam_from_model;
uniform mat4 u_clip_from_cam;
out vec3 v_pos_cam;
out vec3 v_normal_cam;
out vec3 v_color;
void main() {
  vec4 p = u_cam_from_model * vec4(a_position, 1.0);
  v_pos_cam = p.xyz;
  v_normal_cam = u_normal_cam_from_model * a_normal;
  v_color = a_color;
  gl_Position = u_clip_from_cam * p;
}
)";

// Colour is written B, G, R, A so that the bytes read back are the frame's BGR order.
constexpr char kFragmentShader[] = R"(#version 300 es
precision highp float;
precision highp int;
uniform highp sampler2D u_real_depth;
uniform int u_occlusion;
uniform vec2 u_depth_scale;   // real-depth texels per frame pixel
uniform ivec2 u_depth_max;    // last texel
uniform float u_occlusion_factor;  // 1 + tolerance
uniform vec3 u_light_cam;
uniform float u_ambient;
uniform float u_diffuse;
in vec3 v_pos_cam;
in vec3 v_normal_cam;
in vec3 v_color;
layout(location = 0) out vec4 o_bgra;
void main() {
  if (u_occlusion != 0) {
    ivec2 t = min(ivec2(floor(gl_FragCoord.xy * u_depth_scale)), u_depth_max);
    float real = texelFetch(u_real_depth, t, 0).r;
    if (real > 0.0 && v_pos_cam.z > real * u_occlusion_factor) discard;
  }
  vec3 n = normalize(v_normal_cam);
  if (dot(n, v_pos_cam) > 0.0) n = -n;  // two-sided: the side facing the camera
  vec3 c = clamp(v_color * (u_ambient + u_diffuse * max(dot(n, u_light_cam), 0.0)), 0.0, 1.0);
  o_bgra = vec4(c.bgr, 1.0);
}
)";

}  // namespace

absl::Status InserterOptions::Check() const {
  if (max_models < 1) return InvalidField("max_models", absl::StrCat("must be >= 1, got ", max_models));
  if (max_vertices_per_model < 3) {
    return InvalidField("max_vertices_per_model", absl::StrCat("must be >= 3, got ", max_vertices_per_model));
  }
  if (max_triangles_per_model < 1) {
    return InvalidField("max_triangles_per_model", absl::StrCat("must be >= 1, got ", max_triangles_per_model));
  }
  if (jpeg_quality < 1 || jpeg_quality > 100) {
    return InvalidField("jpeg_quality", absl::StrCat("must be in [1, 100], got ", jpeg_quality));
  }
  if (!std::isfinite(occlusion_tolerance) || occlusion_tolerance < 0.0) {
    return InvalidField("occlusion_tolerance", absl::StrCat("must be finite and >= 0, got ", occlusion_tolerance));
  }
  if (!std::isfinite(ambient) || ambient < 0.0)
    return InvalidField("ambient", absl::StrCat("must be >= 0, got ", ambient));
  if (!std::isfinite(diffuse) || diffuse < 0.0)
    return InvalidField("diffuse", absl::StrCat("must be >= 0, got ", diffuse));
  if (!light_direction_cam.allFinite() || light_direction_cam.norm() == 0.0) {
    return InvalidField("light_direction_cam", "must be finite and non-zero");
  }
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<Inserter>> Inserter::Create(const CameraIntrinsics& camera,
                                                           const InserterOptions& options) {
  MARRT_RETURN_IF_ERROR(options.Check());
  MARRT_RETURN_IF_ERROR(PrefixField(camera.Check(), "camera"));
  std::unique_ptr<Inserter> inserter(new Inserter());
  inserter->camera_ = camera;
  inserter->options_ = options;
  auto context = EglContext::Create();
  if (!context.ok()) return absl::FailedPreconditionError(context.status().message());
  inserter->context_ = std::move(*context);
  MARRT_RETURN_IF_ERROR(inserter->Init());
  // Leave no thread holding the context: every call makes it current where it is made.
  MARRT_RETURN_IF_ERROR(inserter->context_->Release());
  return inserter;
}

absl::Status Inserter::Init() {
  while (glGetError() != GL_NO_ERROR) {
  }
  GLint max_size[2] = {0, 0}, max_rb = 0;
  glGetIntegerv(GL_MAX_VIEWPORT_DIMS, max_size);
  glGetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &max_rb);
  if (camera_.width > std::min(max_size[0], max_rb) || camera_.height > std::min(max_size[1], max_rb)) {
    return InvalidField("camera", absl::StrCat(camera_.width, "x", camera_.height, " exceeds the GL limits of '",
                                               context_->Renderer(), "'"));
  }
  glDisable(GL_DITHER);  // dithering would make the 8-bit colour depend on the pixel position
  MARRT_ASSIGN_OR_RETURN(program_, LinkGlProgram(kVertexShader, kFragmentShader, "inserter shader"));
  color_rb_ = GlRenderbuffer(GL_RGBA8, camera_.width, camera_.height);
  depth_rb_ = GlRenderbuffer(GL_DEPTH_COMPONENT24, camera_.width, camera_.height);
  glGenFramebuffers(1, &fbo_);
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, color_rb_);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth_rb_);
  MARRT_RETURN_IF_ERROR(GlFramebufferComplete("inserter"));
  // A 1x1 stand-in so that the sampler always has a complete texture.
  real_depth_tex_ = GlSingleLevelTexture(GL_R32F, 1, 1);
  const float zero = 0.0f;
  glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, 1, 1, GL_RED, GL_FLOAT, &zero);
  real_depth_size_ = cv::Size(1, 1);
  return GlCheck("inserter setup");
}

Inserter::~Inserter() {
  if (context_ == nullptr || !context_->MakeCurrent().ok()) return;  // the context's end frees all
  for (auto& [id, model] : models_) DeleteModel(&model);
  glDeleteFramebuffers(1, &fbo_);
  const GLuint renderbuffers[] = {color_rb_, depth_rb_};
  glDeleteRenderbuffers(2, renderbuffers);
  glDeleteTextures(1, &real_depth_tex_);
  glDeleteProgram(program_);
}

void Inserter::DeleteModel(GpuModel* model) {
  glDeleteVertexArrays(1, &model->vao);
  const GLuint buffers[] = {model->vbo, model->ibo};
  glDeleteBuffers(2, buffers);
  *model = GpuModel();
}

absl::Status Inserter::AddModel(const std::string& model_id, const Mesh& mesh) {
  if (model_id.empty()) return InvalidField("model_id", "is empty");
  const auto existing = models_.find(model_id);
  if (existing == models_.end() && static_cast<int>(models_.size()) >= options_.max_models) {
    return FieldError(absl::StatusCode::kResourceExhausted, "model_id",
                      absl::StrCat("'", model_id, "' would exceed max_models ", options_.max_models));
  }
  MeshLimits limits;
  limits.max_vertices = options_.max_vertices_per_model;
  limits.max_triangles = options_.max_triangles_per_model;
  MARRT_RETURN_IF_ERROR(ValidateMesh(mesh, limits));

  // Interleaved position, normal, colour: 9 floats a vertex.
  std::vector<float> vertices;
  vertices.reserve(mesh.positions.size() * 9);
  GpuModel model;
  model.box_min = Eigen::Vector3d::Constant(INFINITY);
  model.box_max = Eigen::Vector3d::Constant(-INFINITY);
  for (size_t i = 0; i < mesh.positions.size(); ++i) {
    const Eigen::Vector3f& p = mesh.positions[i];
    const Eigen::Vector3f& n = mesh.normals[i];
    const Eigen::Vector3f& c = mesh.colors[i];
    vertices.insert(vertices.end(), {p.x(), p.y(), p.z(), n.x(), n.y(), n.z(), c.x(), c.y(), c.z()});
    model.box_min = model.box_min.cwiseMin(p.cast<double>());
    model.box_max = model.box_max.cwiseMax(p.cast<double>());
  }
  MARRT_RETURN_IF_ERROR(context_->MakeCurrent());
  glGenVertexArrays(1, &model.vao);
  glBindVertexArray(model.vao);
  glGenBuffers(1, &model.vbo);
  glBindBuffer(GL_ARRAY_BUFFER, model.vbo);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(vertices.size() * sizeof(float)), vertices.data(),
               GL_STATIC_DRAW);
  glGenBuffers(1, &model.ibo);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, model.ibo);
  glBufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(mesh.indices.size() * sizeof(uint32_t)),
               mesh.indices.data(), GL_STATIC_DRAW);
  constexpr GLsizei kStride = 9 * sizeof(float);
  for (GLuint a = 0; a < 3; ++a) {
    glEnableVertexAttribArray(a);
    // GL takes a buffer offset as a pointer.
    glVertexAttribPointer(a, 3, GL_FLOAT, GL_FALSE, kStride,
                          reinterpret_cast<void*>(3 * a * sizeof(float)));  // NOLINT(performance-no-int-to-ptr)
  }
  glBindVertexArray(0);
  model.index_count = static_cast<int>(mesh.indices.size());
  absl::Status uploaded = GlCheck("model upload");
  if (!uploaded.ok()) {
    DeleteModel(&model);
  } else {
    if (existing != models_.end()) DeleteModel(&existing->second);
    models_[model_id] = model;
  }
  MARRT_RETURN_IF_ERROR(context_->Release());
  return uploaded;
}

absl::Status Inserter::RemoveModel(const std::string& model_id) {
  const auto it = models_.find(model_id);
  if (it == models_.end())
    return FieldError(absl::StatusCode::kNotFound, "model_id", absl::StrCat("no model '", model_id, "'"));
  MARRT_RETURN_IF_ERROR(context_->MakeCurrent());
  DeleteModel(&it->second);
  models_.erase(it);
  return context_->Release();
}

absl::Status Inserter::CheckInputs(const cv::Mat& bgr, const cv::Mat& real_depth, const std::vector<ModelDraw>& draws,
                                   double near, double far) const {
  if (bgr.type() != CV_8UC3 || bgr.cols != camera_.width || bgr.rows != camera_.height) {
    return InvalidField("bgr",
                        absl::StrCat("must be CV_8UC3 ", camera_.width, "x", camera_.height, " (the camera), got ",
                                     cv::typeToString(bgr.type()), " ", bgr.cols, "x", bgr.rows));
  }
  if (!real_depth.empty() &&
      (real_depth.type() != CV_32FC1 || real_depth.cols > camera_.width || real_depth.rows > camera_.height)) {
    return InvalidField("real_depth", absl::StrCat("must be empty or CV_32FC1 of at most ", camera_.width, "x",
                                                   camera_.height, ", got ", cv::typeToString(real_depth.type()), " ",
                                                   real_depth.cols, "x", real_depth.rows));
  }
  MARRT_RETURN_IF_ERROR(CheckClipRange(near, far));
  for (size_t i = 0; i < draws.size(); ++i) {
    const std::string field = absl::StrCat("draws[", i, "]");
    if (models_.count(draws[i].model_id) == 0) {
      return FieldError(absl::StatusCode::kNotFound, field + ".model_id",
                        absl::StrCat("no model '", draws[i].model_id, "' (AddModel it first)"));
    }
    const Eigen::Matrix4d& m = draws[i].cam_from_model;
    if (!m.allFinite()) return InvalidField(field + ".cam_from_model", "has a non-finite entry");
    if (m.row(3) != Eigen::RowVector4d(0, 0, 0, 1)) {
      return InvalidField(field + ".cam_from_model", "must be affine (last row 0 0 0 1)");
    }
    if (!(std::abs(m.topLeftCorner<3, 3>().determinant()) > 1e-12)) {
      return InvalidField(field + ".cam_from_model", "has a singular 3x3 part");
    }
  }
  return absl::OkStatus();
}

cv::Rect Inserter::ScreenBounds(const GpuModel& model, const Eigen::Matrix4d& cam_from_model, double near,
                                double far) const {
  const cv::Rect frame(0, 0, camera_.width, camera_.height);
  double u_min = INFINITY, u_max = -INFINITY, v_min = INFINITY, v_max = -INFINITY;
  int in_front = 0, before_far = 0;
  for (int corner = 0; corner < 8; ++corner) {
    const Eigen::Vector3d p_model((corner & 1) ? model.box_max.x() : model.box_min.x(),
                                  (corner & 2) ? model.box_max.y() : model.box_min.y(),
                                  (corner & 4) ? model.box_max.z() : model.box_min.z());
    const Eigen::Vector3d p = cam_from_model.topLeftCorner<3, 3>() * p_model + cam_from_model.topRightCorner<3, 1>();
    if (p.z() >= near) ++in_front;
    if (p.z() <= far) ++before_far;
    if (p.z() < near) continue;
    const double u = camera_.fx * p.x() / p.z() + camera_.cx, v = camera_.fy * p.y() / p.z() + camera_.cy;
    u_min = std::min(u_min, u);
    u_max = std::max(u_max, u);
    v_min = std::min(v_min, v);
    v_max = std::max(v_max, v);
  }
  if (in_front == 0 || before_far == 0) return {};  // wholly before near or beyond far
  if (in_front < 8) return frame;                   // the near plane cuts the box: its image is unbounded
  // Pixel centres inside the hull of the projected corners, one pixel of margin for rounding.
  const double lo_u = std::max(std::floor(u_min) - 1.0, -1.0),
               hi_u = std::min(std::ceil(u_max) + 1.0, double(frame.width));
  const double lo_v = std::max(std::floor(v_min) - 1.0, -1.0),
               hi_v = std::min(std::ceil(v_max) + 1.0, double(frame.height));
  if (hi_u < lo_u || hi_v < lo_v) return {};
  const cv::Rect box(static_cast<int>(lo_u), static_cast<int>(lo_v), static_cast<int>(hi_u - lo_u) + 1,
                     static_cast<int>(hi_v - lo_v) + 1);
  return box & frame;
}

bool Inserter::UploadRealDepth(const cv::Mat& real_depth, const cv::Rect& region) {
  if (!options_.occlusion || real_depth.empty()) return false;
  const double sx = double(real_depth.cols) / camera_.width, sy = double(real_depth.rows) / camera_.height;
  // The texels that pixel centres (i + 0.5) * scale of the region fall on, one texel of margin
  // for the shader's float rounding.
  const int tx0 = std::max(0, static_cast<int>(std::floor((region.x + 0.5) * sx)) - 1);
  const int ty0 = std::max(0, static_cast<int>(std::floor((region.y + 0.5) * sy)) - 1);
  const int tx1 = std::min(real_depth.cols - 1, static_cast<int>(std::floor((region.br().x - 0.5) * sx)) + 1);
  const int ty1 = std::min(real_depth.rows - 1, static_cast<int>(std::floor((region.br().y - 0.5) * sy)) + 1);
  const cv::Rect texels(tx0, ty0, tx1 - tx0 + 1, ty1 - ty0 + 1);
  depth_staging_.create(texels.size(), CV_32FC1);
  for (int r = 0; r < texels.height; ++r) {
    const float* src = real_depth.ptr<float>(texels.y + r) + texels.x;
    float* dst = depth_staging_.ptr<float>(r);
    for (int c = 0; c < texels.width; ++c) dst[c] = std::isfinite(src[c]) && src[c] > 0.0f ? src[c] : 0.0f;
  }
  glActiveTexture(GL_TEXTURE0);
  if (real_depth_size_ != real_depth.size()) {
    glDeleteTextures(1, &real_depth_tex_);
    real_depth_tex_ = GlSingleLevelTexture(GL_R32F, real_depth.cols, real_depth.rows);
    real_depth_size_ = real_depth.size();
  }
  glBindTexture(GL_TEXTURE_2D, real_depth_tex_);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
  glTexSubImage2D(GL_TEXTURE_2D, 0, texels.x, texels.y, texels.width, texels.height, GL_RED, GL_FLOAT,
                  depth_staging_.data);
  const GLint loc_scale = glGetUniformLocation(program_, "u_depth_scale");
  glUniform2f(loc_scale, static_cast<float>(sx), static_cast<float>(sy));
  glUniform2i(glGetUniformLocation(program_, "u_depth_max"), real_depth.cols - 1, real_depth.rows - 1);
  return true;
}

absl::StatusOr<cv::Mat> Inserter::Composite(const cv::Mat& bgr, const cv::Mat& real_depth,
                                            const std::vector<ModelDraw>& draws, double near, double far,
                                            InsertReport* report) {
  MARRT_RETURN_IF_ERROR(CheckInputs(bgr, real_depth, draws, near, far));
  InsertReport local;
  InsertReport& rep = report != nullptr ? *report : local;
  rep = InsertReport();

  // Which draws can be seen, and the region they can cover.
  std::vector<const ModelDraw*> visible;
  cv::Rect region;
  for (const ModelDraw& d : draws) {
    const cv::Rect box = ScreenBounds(models_.at(d.model_id), d.cam_from_model, near, far);
    if (box.empty()) {
      ++rep.models_outside;
      continue;
    }
    visible.push_back(&d);
    region = region.empty() ? box : (region | box);
  }
  if (!options_.scissor_to_models && !visible.empty()) region = cv::Rect(0, 0, camera_.width, camera_.height);
  rep.region = region;
  rep.models_drawn = static_cast<int>(visible.size());
  if (visible.empty()) {
    Stopwatch blend;
    cv::Mat out = bgr.clone();
    rep.blend_micros = blend.ElapsedMicros();
    return out;
  }

  MARRT_RETURN_IF_ERROR(context_->MakeCurrent());
  glUseProgram(program_);
  Stopwatch upload;
  const bool occlude = UploadRealDepth(real_depth, region);
  rep.upload_micros = upload.ElapsedMicros();

  Stopwatch render;
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
  glViewport(0, 0, camera_.width, camera_.height);
  // The whole target is cleared: llvmpipe (and tiled GPUs) clear a whole surface lazily, while a
  // scissored clear writes every pixel. Drawing is scissored to the region (a safety net: the
  // region bounds every fragment) and only the region is read back.
  const GLfloat clear_color[4] = {0, 0, 0, 0};
  const GLfloat clear_depth = 1.0f;
  glDisable(GL_SCISSOR_TEST);
  glClearBufferfv(GL_COLOR, 0, clear_color);
  glClearBufferfv(GL_DEPTH, 0, &clear_depth);
  // Image row r is GL window row r (model_view.h, internal convention): no flips.
  glEnable(GL_SCISSOR_TEST);
  glScissor(region.x, region.y, region.width, region.height);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glDisable(GL_CULL_FACE);
  glDisable(GL_BLEND);

  const Eigen::Vector3f light = options_.light_direction_cam.normalized().cast<float>();
  glUniformMatrix4fv(glGetUniformLocation(program_, "u_clip_from_cam"), 1, GL_FALSE,
                     ColumnMajor(GlProjectionFromIntrinsics(camera_, near, far)).data());
  glUniform1i(glGetUniformLocation(program_, "u_real_depth"), 0);
  glUniform1i(glGetUniformLocation(program_, "u_occlusion"), occlude ? 1 : 0);
  glUniform1f(glGetUniformLocation(program_, "u_occlusion_factor"),
              static_cast<float>(1.0 + options_.occlusion_tolerance));
  glUniform3f(glGetUniformLocation(program_, "u_light_cam"), light.x(), light.y(), light.z());
  glUniform1f(glGetUniformLocation(program_, "u_ambient"), static_cast<float>(options_.ambient));
  glUniform1f(glGetUniformLocation(program_, "u_diffuse"), static_cast<float>(options_.diffuse));
  if (!occlude) glBindTexture(GL_TEXTURE_2D, real_depth_tex_);
  const GLint loc_model = glGetUniformLocation(program_, "u_cam_from_model");
  const GLint loc_normal = glGetUniformLocation(program_, "u_normal_cam_from_model");
  for (const ModelDraw* d : visible) {
    const GpuModel& model = models_.at(d->model_id);
    const Eigen::Matrix3f normal_from_model =
        d->cam_from_model.topLeftCorner<3, 3>().inverse().transpose().cast<float>();
    glUniformMatrix4fv(loc_model, 1, GL_FALSE, ColumnMajor(d->cam_from_model).data());
    glUniformMatrix3fv(loc_normal, 1, GL_FALSE, normal_from_model.data());  // Eigen is column-major
    glBindVertexArray(model.vao);
    glDrawElements(GL_TRIANGLES, model.index_count, GL_UNSIGNED_INT, nullptr);
  }
  glBindVertexArray(0);
  readback_.create(region.size(), CV_8UC4);
  glPixelStorei(GL_PACK_ALIGNMENT, 4);
  glReadPixels(region.x, region.y, region.width, region.height, GL_RGBA, GL_UNSIGNED_BYTE, readback_.data);
  glDisable(GL_SCISSOR_TEST);
  const absl::Status drawn = GlCheck("inserter draw");
  rep.render_micros = render.ElapsedMicros();
  MARRT_RETURN_IF_ERROR(context_->Release());
  MARRT_RETURN_IF_ERROR(drawn);

  Stopwatch blend;
  cv::Mat out = bgr.clone();
  for (int r = 0; r < region.height; ++r) {
    const uint8_t* src = readback_.ptr<uint8_t>(r);
    uint8_t* dst = out.ptr<uint8_t>(region.y + r) + 3 * region.x;
    for (int c = 0; c < region.width; ++c, src += 4, dst += 3) {
      if (src[3] != 0) {
        dst[0] = src[0];
        dst[1] = src[1];
        dst[2] = src[2];
      }
    }
  }
  rep.blend_micros = blend.ElapsedMicros();
  return out;
}

absl::StatusOr<std::string> Inserter::CompositeJpeg(const cv::Mat& bgr, const cv::Mat& real_depth,
                                                    const std::vector<ModelDraw>& draws, double near, double far,
                                                    InsertReport* report) {
  InsertReport local;
  InsertReport* rep = report != nullptr ? report : &local;
  MARRT_ASSIGN_OR_RETURN(const cv::Mat composite, Composite(bgr, real_depth, draws, near, far, rep));
  Stopwatch encode;
  auto jpeg = EncodeJpeg(composite, options_.jpeg_quality);
  rep->encode_micros = encode.ElapsedMicros();
  return jpeg;
}

}  // namespace marrt
