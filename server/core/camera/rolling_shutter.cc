#include "server/core/camera/rolling_shutter.h"

#include <cmath>

#include <Eigen/Geometry>

namespace marrt {

ShutterCorrection::ShutterCorrection(const CameraIntrinsics& intrinsics, const CameraVelocity& velocity,
                                     double scene_depth) {
  if (!(intrinsics.readout_s > 0.0) || intrinsics.height < 2 || !velocity.angular_rad_s.allFinite() ||
      !velocity.linear_per_s.allFinite()) {
    return;
  }
  active_ = true;
  seconds_per_row_ = intrinsics.readout_s / (intrinsics.height - 1);
  middle_row_ = 0.5 * (intrinsics.height - 1);
  velocity_ = velocity;
  scene_depth_ = scene_depth > 0.0 && std::isfinite(scene_depth) ? scene_depth : 0.0;
}

Eigen::Vector2d ShutterCorrection::ToMiddleRow(const Eigen::Vector2d& xy, double pixel_row, double depth) const {
  if (!active_) return xy;
  const double tau = RowTime(pixel_row);
  const Eigen::Vector3d turn = tau * velocity_.angular_rad_s;
  const double angle = turn.norm();
  // cam(τ)_from_cam(mid) turns by `turn`: the middle row's camera sees the ray turned back.
  const Eigen::Matrix3d mid_from_tau =
      angle < 1e-12 ? Eigen::Matrix3d::Identity() : Eigen::AngleAxisd(-angle, turn / angle).toRotationMatrix();
  const Eigen::Vector3d ray = mid_from_tau * xy.homogeneous();
  Eigen::Vector3d x_mid = ray;
  if (!(depth > 0.0 && std::isfinite(depth))) depth = scene_depth_;
  if (depth > 0.0 && std::isfinite(depth) && ray.z() > 1e-9) {
    // The point on the ray whose depth in the middle row's camera is `depth`, moved back by the
    // translation of the rows' time: X_mid = s · ray − mid_from_tau · τ v.
    const Eigen::Vector3d shift = mid_from_tau * (tau * velocity_.linear_per_s);
    x_mid = (depth + shift.z()) / ray.z() * ray - shift;
  }
  if (!(x_mid.z() > 1e-9 * x_mid.norm())) return xy;  // behind the camera: no rolling-shutter shift
  return x_mid.hnormalized();
}

void ShutterCorrection::ToMiddleRow(const std::vector<cv::Point2f>& pixels, std::vector<Eigen::Vector2d>* xy,
                                    const std::vector<double>* depths) const {
  if (!active_) return;
  for (size_t i = 0; i < pixels.size() && i < xy->size(); ++i) {
    const double depth = depths != nullptr && i < depths->size() ? (*depths)[i] : 0.0;
    (*xy)[i] = ToMiddleRow((*xy)[i], pixels[i].y, depth);
  }
}

}  // namespace marrt
