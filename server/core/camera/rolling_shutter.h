// Rolling shutter (beyond the thesis; issue 18). Phone sensors read their rows one after the
// other, top row first, over the readout time (CameraIntrinsics::readout_s), so a moving camera
// sees each row from a slightly different pose. With the camera's velocity over the readout taken
// as constant (the motion model's), ShutterCorrection moves a feature's normalised coordinates to
// where the camera at the frame's middle row would see them: with τ = readout_s · (row /
// (height − 1) − ½) the row's time from the middle row, cam(τ)_from_cam(mid) = (Exp(τ ω), τ v),
// and a point at depth z seen at x is at X_mid = Exp(τ ω)ᵀ (z [x 1]ᵀ − τ v). The middle row is
// the one the frame's pose (and the synthetic footage's ground truth) refers to. Tracking, PnP,
// triangulation and bundle adjustment then all see one global-shutter camera per frame. A feature
// with no map point yet is taken at the scene's depth. O(1) a point.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "server/core/camera/camera_intrinsics.h"
#include "server/core/util/camera_velocity.h"

namespace marrt {

class ShutterCorrection {
 public:
  ShutterCorrection() = default;  // none: a global shutter, or no motion known

  // Inactive when the camera has no readout time or the velocity is not finite. `scene_depth`:
  // the depth taken for a feature whose own is not known (the median of the map points in view;
  // 0: none, and only the turn is undone for such a feature). Undoing only the turn is worse
  // than nothing where the translation offsets it, as when orbiting what is looked at.
  ShutterCorrection(const CameraIntrinsics& intrinsics, const CameraVelocity& velocity, double scene_depth = 0.0);

  bool active() const { return active_; }

  // τ: the time image row `pixel_row` is read, seconds from the middle row (0 when inactive).
  double RowTime(double pixel_row) const { return seconds_per_row_ * (pixel_row - middle_row_); }

  // Normalised coordinates `xy` of a feature seen at image row `pixel_row`, as the middle row's
  // camera sees them (unchanged when inactive). `depth`: the feature's depth along the optical
  // axis, map units; 0 (or not finite) when unknown, and the scene depth is taken.
  Eigen::Vector2d ToMiddleRow(const Eigen::Vector2d& xy, double pixel_row, double depth = 0.0) const;
  // `xy` holds the normalised coordinates of `pixels` (PointRectifier::ToNormalized); each is
  // moved in place. `depths`: none, or one per pixel.
  void ToMiddleRow(const std::vector<cv::Point2f>& pixels, std::vector<Eigen::Vector2d>* xy,
                   const std::vector<double>* depths = nullptr) const;

 private:
  bool active_ = false;
  double seconds_per_row_ = 0.0;  // readout_s / (height − 1)
  double middle_row_ = 0.0;       // (height − 1) / 2
  CameraVelocity velocity_;
  double scene_depth_ = 0.0;
};

}  // namespace marrt
