#include "server/core/register/depth_estimator.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "server/core/util/field_error.h"

namespace marrt {
namespace {

cv::Mat ToCv(const Eigen::Matrix3d& m) {
  cv::Mat out(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) out.at<double>(r, c) = m(r, c);
  }
  return out;
}

absl::Status CheckImage(const cv::Mat& image, const CameraIntrinsics& camera, absl::string_view name) {
  if (image.empty() || image.type() != CV_8UC1) return InvalidField(name, "must be an 8-bit one-channel image");
  if (image.cols != camera.width || image.rows != camera.height) {
    return InvalidField(
        name, absl::StrFormat("is %dx%d but the camera is %dx%d", image.cols, image.rows, camera.width, camera.height));
  }
  return absl::OkStatus();
}

// The matcher's view of a rectified pair: transposed when the baseline runs vertically, flipped
// when the second view lies to the left (or above), so that the key view is the left image.
struct PairOrientation {
  bool transpose = false;
  bool flip = false;

  cv::Mat Apply(const cv::Mat& image) const {
    cv::Mat out = image;
    if (transpose) out = out.t();
    if (flip) {
      cv::Mat flipped;
      cv::flip(out, flipped, 1);
      out = flipped;
    }
    return out;
  }
  cv::Mat Undo(const cv::Mat& image) const {
    cv::Mat out = image;
    if (flip) {
      cv::Mat flipped;
      cv::flip(out, flipped, 1);
      out = flipped;
    }
    if (transpose) out = out.t();
    return out;
  }
};

// Both images of the camera's size, `other_from_key` finite; a pair that cannot be rectified
// usefully (no baseline, baseline along the optical axis) is refused. Returns the baseline.
absl::StatusOr<double> CheckPair(const cv::Mat& key_gray, const cv::Mat& other_gray, const Rigid3d& other_from_key,
                                 const CameraIntrinsics& camera, double min_lateral_fraction) {
  if (absl::Status s = CheckImage(key_gray, camera, "key_gray"); !s.ok()) return s;
  if (absl::Status s = CheckImage(other_gray, camera, "other_gray"); !s.ok()) return s;
  const Eigen::Vector3d t = other_from_key.translation;
  if (!t.allFinite() || !other_from_key.rotation.coeffs().allFinite()) {
    return InvalidField("other_from_key", "is not finite");
  }
  const double baseline = t.norm();
  if (!(baseline > 0.0)) return absl::FailedPreconditionError("the two views have no baseline");
  // The second camera's centre in the key camera: its direction against the optical axis.
  const Eigen::Vector3d centre = -(other_from_key.rotation.conjugate() * t);
  const double lateral = centre.head<2>().norm() / baseline;
  if (lateral < min_lateral_fraction) {
    return absl::FailedPreconditionError(absl::StrFormat(
        "the baseline runs along the optical axis (lateral fraction %.2f < %.2f): no useful rectification", lateral,
        min_lateral_fraction));
  }
  return baseline;
}

// The pair at working size, and the camera scaled to it.
struct WorkingPair {
  cv::Mat key, other;
  CameraIntrinsics camera;
};

WorkingPair ResizeToWorking(const cv::Mat& key_gray, const cv::Mat& other_gray, const CameraIntrinsics& camera,
                            int working_width) {
  WorkingPair pair{key_gray, other_gray, camera};
  if (working_width > 0 && working_width != camera.width) {
    const int w = working_width;
    const int h = std::max(1, static_cast<int>(std::lround(static_cast<double>(camera.height) * w / camera.width)));
    pair.camera = camera.Resized(w, h);
    cv::resize(key_gray, pair.key, cv::Size(w, h), 0, 0, cv::INTER_AREA);
    cv::resize(other_gray, pair.other, cv::Size(w, h), 0, 0, cv::INTER_AREA);
  }
  return pair;
}

// The rectified pair and the rectification of the key view: r1 rotates key-camera rays into the
// rectified key camera, p1 / p2 project the rectified cameras.
struct RectifiedPair {
  cv::Mat key, other;
  cv::Mat r1, p1, p2;
};

// The working pair rectified for `other_from_key` (OpenCV's R, T map the first camera's points
// into the second's); lens distortion is removed on the way.
absl::StatusOr<RectifiedPair> Rectify(const WorkingPair& pair, const Rigid3d& other_from_key) {
  const Eigen::Vector3d t = other_from_key.translation;
  const cv::Size size(pair.camera.width, pair.camera.height);
  const cv::Mat k = cv::Mat(pair.camera.CvK());
  const cv::Mat dist = pair.camera.CvDistortion();
  RectifiedPair rect;
  cv::Mat r2, q;
  const cv::Mat r = ToCv(other_from_key.RotationMatrix());
  const cv::Mat tv = (cv::Mat_<double>(3, 1) << t.x(), t.y(), t.z());
  try {
    cv::stereoRectify(k, dist, k, dist, size, r, tv, rect.r1, r2, rect.p1, rect.p2, q, cv::CALIB_ZERO_DISPARITY, 1.0,
                      size);
  } catch (const cv::Exception& e) {
    return absl::FailedPreconditionError(absl::StrCat("stereo rectification failed: ", e.what()));
  }
  cv::Mat map1x, map1y, map2x, map2y;
  cv::initUndistortRectifyMap(k, dist, rect.r1, rect.p1, size, CV_32FC1, map1x, map1y);
  cv::initUndistortRectifyMap(k, dist, r2, rect.p2, size, CV_32FC1, map2x, map2y);
  cv::remap(pair.key, rect.key, map1x, map1y, cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
  cv::remap(pair.other, rect.other, map2x, map2y, cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
  return rect;
}

// Every key pixel takes the depth (and point) of the rectified pixel its ray meets, when that
// pixel's disparity is at least `min_disparity_px` and the point lies in front of the key camera;
// also the valid fraction and the median disparity of those pixels.
void BackmapDepth(const cv::Mat& disparity_rect, const RectifiedPair& rect, double f_b, const cv::Size& size,
                  const std::vector<cv::Point2f>& rays, double min_disparity_px, KeyframeDepth* out) {
  const double f_rect = rect.p1.at<double>(0, 0);
  const Eigen::Matrix3d rect_from_key =
      Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(rect.r1.ptr<double>());
  const Eigen::Matrix3d key_from_rect = rect_from_key.transpose();
  const double cx_rect = rect.p1.at<double>(0, 2), cy_rect = rect.p1.at<double>(1, 2);
  const double min_d16 = 16.0 * min_disparity_px;

  out->depth = cv::Mat::zeros(size, CV_32F);
  out->points = cv::Mat::zeros(size, CV_32FC3);
  std::vector<float> disparities;
  int valid = 0;
  for (int y = 0; y < size.height; ++y) {
    float* row = out->depth.ptr<float>(y);
    for (int x = 0; x < size.width; ++x) {
      const cv::Point2f& ray = rays[static_cast<size_t>(y) * size.width + x];
      const Eigen::Vector3d in_rect = rect_from_key * Eigen::Vector3d(ray.x, ray.y, 1.0);
      const cv::Point2d p(f_rect * in_rect.x() / in_rect.z() + cx_rect, f_rect * in_rect.y() / in_rect.z() + cy_rect);
      const int u = static_cast<int>(std::lround(p.x)), v = static_cast<int>(std::lround(p.y));
      if (u < 0 || v < 0 || u >= size.width || v >= size.height) continue;
      const int16_t d16 = disparity_rect.at<int16_t>(v, u);
      if (d16 <= 0 || d16 < min_d16) continue;
      const double z_rect = 16.0 * f_b / d16;
      const Eigen::Vector3d x_rect(z_rect * (p.x - cx_rect) / f_rect, z_rect * (p.y - cy_rect) / f_rect, z_rect);
      const Eigen::Vector3d x_key = key_from_rect * x_rect;
      if (!(x_key.z() > 0.0)) continue;
      row[x] = static_cast<float>(x_key.z());
      out->points.at<cv::Vec3f>(y, x) =
          cv::Vec3f(static_cast<float>(x_key.x()), static_cast<float>(x_key.y()), static_cast<float>(x_key.z()));
      disparities.push_back(d16 / 16.0f);
      ++valid;
    }
  }
  out->valid_fraction = static_cast<double>(valid) / size.area();
  if (!disparities.empty()) {
    auto mid = disparities.begin() + disparities.size() / 2;
    std::nth_element(disparities.begin(), mid, disparities.end());
    out->median_disparity_px = *mid;
  }
}

}  // namespace

absl::Status DepthEstimatorOptions::Check() const {
  if (working_width < 0) return InvalidField("working_width", "must be >= 0 (0: full size)");
  if (matcher != "sgbm_3way" && matcher != "sgbm" && matcher != "bm") {
    return InvalidField("matcher", "must be sgbm_3way, sgbm or bm");
  }
  if (num_disparities < 16 || num_disparities % 16 != 0) {
    return InvalidField("num_disparities", "must be a positive multiple of 16");
  }
  if (block_size < 1 || block_size % 2 == 0 || block_size > 31) return InvalidField("block_size", "must be odd, 1..31");
  if (matcher == "bm" && block_size < 5) return InvalidField("block_size", "must be >= 5 for bm");
  if (uniqueness_ratio < 0 || uniqueness_ratio > 100) return InvalidField("uniqueness_ratio", "must be in [0, 100]");
  if (speckle_window < 0) return InvalidField("speckle_window", "must be >= 0");
  if (speckle_range < 0) return InvalidField("speckle_range", "must be >= 0");
  if (max_left_right_diff < -1) return InvalidField("max_left_right_diff", "must be >= -1 (-1: off)");
  if (!(min_disparity_px >= 0.0) || min_disparity_px >= num_disparities) {
    return InvalidField("min_disparity_px", "must be in [0, num_disparities)");
  }
  if (!(min_lateral_fraction >= 0.0 && min_lateral_fraction <= 1.0)) {
    return InvalidField("min_lateral_fraction", "must be in [0, 1]");
  }
  return absl::OkStatus();
}

DepthEstimator::DepthEstimator(const DepthEstimatorOptions& options) : options_(options) {}

cv::Mat DepthEstimator::MatchRectified(const cv::Mat& left_gray, const cv::Mat& right_gray) const {
  // The matchers leave the first num_disparities columns empty (their search would leave the
  // image); padding both images on that side lets those key pixels match what the second view
  // does show of them.
  const int pad = options_.num_disparities;
  cv::Mat left, right;
  cv::copyMakeBorder(left_gray, left, 0, 0, pad, 0, cv::BORDER_CONSTANT, 0);
  cv::copyMakeBorder(right_gray, right, 0, 0, pad, 0, cv::BORDER_CONSTANT, 0);
  cv::Mat disparity16;
  if (options_.matcher != "bm") {
    const int channels = 1, b = options_.block_size;
    cv::Ptr<cv::StereoSGBM> sgbm = cv::StereoSGBM::create(
        0, options_.num_disparities, b, 8 * channels * b * b, 32 * channels * b * b, options_.max_left_right_diff, 0,
        options_.uniqueness_ratio, options_.speckle_window, options_.speckle_range,
        options_.matcher == "sgbm" ? cv::StereoSGBM::MODE_SGBM : cv::StereoSGBM::MODE_SGBM_3WAY);
    sgbm->compute(left, right, disparity16);
  } else {
    cv::Ptr<cv::StereoBM> bm = cv::StereoBM::create(options_.num_disparities, options_.block_size);
    bm->setUniquenessRatio(options_.uniqueness_ratio);
    bm->setSpeckleWindowSize(options_.speckle_window);
    bm->setSpeckleRange(options_.speckle_range);
    bm->setDisp12MaxDiff(options_.max_left_right_diff);
    bm->compute(left, right, disparity16);
  }
  return disparity16.colRange(pad, disparity16.cols).clone();
}

const std::vector<cv::Point2f>& DepthEstimator::WorkingRays(const CameraIntrinsics& work) const {
  // Normalised, undistorted: the same for every pair of this camera, so computed once.
  if (rays_camera_.width != work.width || rays_camera_.fx != work.fx || rays_camera_.cx != work.cx ||
      rays_camera_.distortion != work.distortion) {
    std::vector<cv::Point2f> pixels;
    pixels.reserve(static_cast<size_t>(work.width) * work.height);
    for (int y = 0; y < work.height; ++y) {
      for (int x = 0; x < work.width; ++x) pixels.emplace_back(static_cast<float>(x), static_cast<float>(y));
    }
    cv::undistortPoints(pixels, rays_, cv::Mat(work.CvK()), work.CvDistortion());
    rays_camera_ = work;
  }
  return rays_;
}

absl::StatusOr<KeyframeDepth> DepthEstimator::Estimate(const cv::Mat& key_gray, const cv::Mat& other_gray,
                                                       const Rigid3d& other_from_key,
                                                       const CameraIntrinsics& camera) const {
  absl::StatusOr<double> baseline =
      CheckPair(key_gray, other_gray, other_from_key, camera, options_.min_lateral_fraction);
  if (!baseline.ok()) return baseline.status();

  KeyframeDepth out;
  Stopwatch watch;
  const WorkingPair work = ResizeToWorking(key_gray, other_gray, camera, options_.working_width);
  out.timings.Add("resize", watch.ElapsedMicros());
  watch = Stopwatch();
  absl::StatusOr<RectifiedPair> rect = Rectify(work, other_from_key);
  if (!rect.ok()) return rect.status();
  out.timings.Add("rectify", watch.ElapsedMicros());
  watch = Stopwatch();
  const double tx = rect->p2.at<double>(0, 3), ty = rect->p2.at<double>(1, 3);
  PairOrientation orientation;
  orientation.transpose = std::abs(ty) > std::abs(tx);
  orientation.flip = (orientation.transpose ? ty : tx) > 0.0;
  const double f_b = std::abs(orientation.transpose ? ty : tx);  // f·B in rectified pixels
  const cv::Mat disparity_rect =
      orientation.Undo(MatchRectified(orientation.Apply(rect->key), orientation.Apply(rect->other)));
  out.timings.Add("match", watch.ElapsedMicros());
  watch = Stopwatch();
  out.intrinsics = work.camera;
  out.baseline = *baseline;
  const cv::Size size(work.camera.width, work.camera.height);
  BackmapDepth(disparity_rect, *rect, f_b, size, WorkingRays(work.camera), options_.min_disparity_px, &out);
  out.timings.Add("backmap", watch.ElapsedMicros());
  return out;
}

}  // namespace marrt
