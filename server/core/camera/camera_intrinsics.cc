#include "server/core/camera/camera_intrinsics.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "server/core/util/field_error.h"

namespace marrt {

absl::Status CameraIntrinsics::Check() const {
  if (width <= 0 || height <= 0) {
    return InvalidField(width <= 0 ? "camera.width" : "camera.height",
                        absl::StrCat("must be positive, got ", width, "x", height));
  }
  const struct {
    const char* name;
    double value;
  } params[] = {{"fx", fx}, {"fy", fy}, {"cx", cx}, {"cy", cy}};
  for (const auto& p : params) {
    if (!std::isfinite(p.value)) return InvalidField(absl::StrCat("camera.", p.name), "is not finite");
  }
  if (fx <= 0.0) return InvalidField("camera.fx", absl::StrCat("must be positive, got ", fx));
  if (fy <= 0.0) return InvalidField("camera.fy", absl::StrCat("must be positive, got ", fy));
  if (cx < 0.0 || cx > width)
    return InvalidField("camera.cx", absl::StrCat(cx, " lies outside the image width ", width));
  if (cy < 0.0 || cy > height)
    return InvalidField("camera.cy", absl::StrCat(cy, " lies outside the image height ", height));
  const size_t n = distortion.size();
  if (n != 0 && n != 4 && n != 5 && n != 8) {
    return InvalidField("camera.distortion", absl::StrCat("must have 0, 4, 5 or 8 coefficients, got ", n));
  }
  for (size_t i = 0; i < n; ++i) {
    if (!std::isfinite(distortion[i])) return InvalidField(absl::StrCat("camera.distortion[", i, "]"), "is not finite");
  }
  if (!(readout_s >= 0.0 && readout_s <= kMaxReadoutS)) {
    return InvalidField("camera.readout_s",
                        absl::StrCat("must lie in [0, ", kMaxReadoutS, "] seconds, got ", readout_s));
  }
  return absl::OkStatus();
}

bool CameraIntrinsics::HasDistortion() const {
  for (double d : distortion) {
    if (d != 0.0) return true;
  }
  return false;
}

CameraIntrinsics CameraIntrinsics::Resized(int new_width, int new_height) const {
  const double sx = static_cast<double>(new_width) / width, sy = static_cast<double>(new_height) / height;
  CameraIntrinsics out = *this;
  out.width = new_width;
  out.height = new_height;
  out.fx = fx * sx;
  out.fy = fy * sy;
  out.cx = (cx + 0.5) * sx - 0.5;
  out.cy = (cy + 0.5) * sy - 0.5;
  return out;
}

Eigen::Vector2d CameraIntrinsics::ProjectNormalized(const Eigen::Vector2d& xy) const {
  if (!HasDistortion()) return NormalizedToPixel(xy);
  double k[8] = {0, 0, 0, 0, 0, 0, 0, 0};  // k1 k2 p1 p2 k3 k4 k5 k6
  for (size_t i = 0; i < distortion.size() && i < 8; ++i) k[i] = distortion[i];
  const double x = xy.x(), y = xy.y(), r2 = x * x + y * y, r4 = r2 * r2, r6 = r4 * r2;
  const double radial = (1.0 + k[0] * r2 + k[1] * r4 + k[4] * r6) / (1.0 + k[5] * r2 + k[6] * r4 + k[7] * r6);
  const double xd = x * radial + 2.0 * k[2] * x * y + k[3] * (r2 + 2.0 * x * x);
  const double yd = y * radial + k[2] * (r2 + 2.0 * y * y) + 2.0 * k[3] * x * y;
  return NormalizedToPixel({xd, yd});
}

Eigen::Matrix3d CameraIntrinsics::K() const {
  Eigen::Matrix3d k;
  k << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return k;
}

cv::Matx33d CameraIntrinsics::CvK() const { return {fx, 0, cx, 0, fy, cy, 0, 0, 1}; }

cv::Mat CameraIntrinsics::CvDistortion() const {
  if (distortion.empty()) return cv::Mat::zeros(1, 5, CV_64F);
  return cv::Mat(distortion, true).reshape(1, 1);
}

}  // namespace marrt
