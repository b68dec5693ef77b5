// Test helper: where a model's origin (or any point in model coordinates) lands in the image, from a TrackResponse's
// ModelView (column-major standard-OpenGL model-view and projection; viewport over the image, row 0 at the top, pixel
// centres at integers as OpenCV has them). Shared by the service and end-to-end tests that check anchors against ground
// truth.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "marrt/v1/marrt.pb.h"

namespace marrt::eval {

inline cv::Point2d ProjectModelPoint(const v1::ModelView& m, int width, int height, const Eigen::Vector3d& point) {
  Eigen::Matrix4d model_view, projection;
  for (int c = 0; c < 4; ++c) {
    for (int r = 0; r < 4; ++r) {
      model_view(r, c) = m.model_view(4 * c + r);
      projection(r, c) = m.projection(4 * c + r);
    }
  }
  const Eigen::Vector4d clip = projection * model_view * point.homogeneous();
  const double x_ndc = clip.x() / clip.w(), y_ndc = clip.y() / clip.w();
  return {(x_ndc + 1.0) * 0.5 * width - 0.5, (1.0 - y_ndc) * 0.5 * height - 0.5};
}

inline cv::Point2d ProjectModelOrigin(const v1::ModelView& m, int width, int height) {
  return ProjectModelPoint(m, width, height, Eigen::Vector3d::Zero());
}

}  // namespace marrt::eval
