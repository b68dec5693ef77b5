#include "server/core/register/depth_reprojector.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

namespace marrt {

cv::Mat ReprojectDepth(const KeyframeDepth& key, const Rigid3d& cam_from_key, const CameraIntrinsics& camera,
                       int hole_radius_px) {
  const float inf = std::numeric_limits<float>::infinity();
  cv::Mat z_buffer(camera.height, camera.width, CV_32F, cv::Scalar(inf));
  const Eigen::Matrix3f r = cam_from_key.RotationMatrix().cast<float>();
  const Eigen::Vector3f t = cam_from_key.translation.cast<float>();
  const bool distorted = camera.HasDistortion();
  const float fx = static_cast<float>(camera.fx), fy = static_cast<float>(camera.fy);
  const float cx = static_cast<float>(camera.cx), cy = static_cast<float>(camera.cy);
  for (int y = 0; y < key.points.rows; ++y) {
    const cv::Vec3f* row = key.points.ptr<cv::Vec3f>(y);
    for (int x = 0; x < key.points.cols; ++x) {
      if (!(row[x][2] > 0.0f)) continue;
      const Eigen::Vector3f p = r * Eigen::Vector3f(row[x][0], row[x][1], row[x][2]) + t;
      if (!(p.z() > 0.0f)) continue;
      float pu, pv;
      if (distorted) {
        const Eigen::Vector2d px = camera.ProjectNormalized(Eigen::Vector2d(p.x() / p.z(), p.y() / p.z()));
        pu = static_cast<float>(px.x());
        pv = static_cast<float>(px.y());
      } else {
        pu = fx * p.x() / p.z() + cx;
        pv = fy * p.y() / p.z() + cy;
      }
      const int u = static_cast<int>(std::floor(pu + 0.5f)), v = static_cast<int>(std::floor(pv + 0.5f));
      if (u < 0 || v < 0 || u >= camera.width || v >= camera.height) continue;
      float& z = z_buffer.at<float>(v, u);
      z = std::min(z, p.z());
    }
  }
  // Holes (the forward mapping's gaps, and the matcher's gaps at occluding edges, where its
  // left-right check fails) take the nearest surface around them within `hole_radius_px`: at an
  // edge that is the occluder, so virtual content next to a real edge is hidden, not shown.
  cv::Mat nearest;
  const int side = 2 * std::max(0, hole_radius_px) + 1;
  cv::erode(z_buffer, nearest, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(side, side)));
  cv::Mat depth(camera.height, camera.width, CV_32F, cv::Scalar(0.0f));
  for (int v = 0; v < camera.height; ++v) {
    const float* z = z_buffer.ptr<float>(v);
    const float* n = nearest.ptr<float>(v);
    float* out = depth.ptr<float>(v);
    for (int u = 0; u < camera.width; ++u) out[u] = z[u] < inf ? z[u] : (n[u] < inf ? n[u] : 0.0f);
  }
  return depth;
}

double ValidDepthFraction(const cv::Mat& depth) {
  if (depth.empty()) return 0.0;
  return static_cast<double>(cv::countNonZero(depth > 0.0f)) / depth.total();
}

}  // namespace marrt
