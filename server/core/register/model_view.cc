#include "server/core/register/model_view.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "server/core/util/field_error.h"

namespace marrt {

absl::Status CheckClipRange(double near, double far) {
  if (!std::isfinite(near) || !(near > 0.0))
    return InvalidField("near", absl::StrCat("must be positive and finite, got ", near));
  if (!std::isfinite(far) || !(far > near)) {
    return InvalidField("far", absl::StrCat("must be finite and exceed near (", near, "), got ", far));
  }
  return absl::OkStatus();
}

Eigen::Matrix4d GlModelView(const Rigid3d& cam_from_world, const Rigid3d& world_from_model, double model_scale) {
  Eigen::Matrix4d m = (cam_from_world * world_from_model).Matrix4();
  m.topLeftCorner<3, 3>() *= model_scale;
  return m;
}

// x_ndc = 2 (u + 0.5) / W - 1 with u = fx x/z + cx, times w = z; likewise y with v, so that
// window y = v + 0.5 (image row 0 at GL's y = 0).
Eigen::Matrix4d GlProjectionFromIntrinsics(const CameraIntrinsics& k, double near, double far) {
  Eigen::Matrix4d p = Eigen::Matrix4d::Zero();
  p(0, 0) = 2.0 * k.fx / k.width;
  p(0, 2) = 2.0 * (k.cx + 0.5) / k.width - 1.0;
  p(1, 1) = 2.0 * k.fy / k.height;
  p(1, 2) = 2.0 * (k.cy + 0.5) / k.height - 1.0;
  p(2, 2) = (far + near) / (far - near);
  p(2, 3) = -2.0 * far * near / (far - near);
  p(3, 2) = 1.0;
  return p;
}

// With (X, Y, Z) = (x, -y, -z) and w = -Z = z: x_ndc = 2 (u + 0.5) / W - 1 as above, and
// y_ndc = 1 - 2 (v + 0.5) / H so that window y = H - (v + 0.5).
Eigen::Matrix4d StandardGlProjectionFromIntrinsics(const CameraIntrinsics& k, double near, double far) {
  Eigen::Matrix4d p = Eigen::Matrix4d::Zero();
  p(0, 0) = 2.0 * k.fx / k.width;
  p(0, 2) = 1.0 - 2.0 * (k.cx + 0.5) / k.width;
  p(1, 1) = 2.0 * k.fy / k.height;
  p(1, 2) = 2.0 * (k.cy + 0.5) / k.height - 1.0;
  p(2, 2) = -(far + near) / (far - near);
  p(2, 3) = -2.0 * far * near / (far - near);
  p(3, 2) = -1.0;
  return p;
}

StandardGlMatrices StandardGlFromCamFromModel(const CameraIntrinsics& camera, const Eigen::Matrix4d& cam_from_model,
                                              double near, double far) {
  const Eigen::Matrix4d gl_from_cv = Eigen::Vector4d(1.0, -1.0, -1.0, 1.0).asDiagonal();
  return {gl_from_cv * cam_from_model, StandardGlProjectionFromIntrinsics(camera, near, far)};
}

std::array<float, 16> ColumnMajor(const Eigen::Matrix4d& m) {
  std::array<float, 16> out;
  for (int c = 0; c < 4; ++c) {
    for (int r = 0; r < 4; ++r) out[4 * c + r] = static_cast<float>(m(r, c));
  }
  return out;
}

}  // namespace marrt
