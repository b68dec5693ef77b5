#include "server/core/understand/pnp_estimator.h"
#include "server/core/util/field_error.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "absl/strings/str_cat.h"

namespace marrt {

absl::Status PnpOptions::Check() const {
  if (!(reprojection_px > 0.0)) return InvalidField("pnp", "reprojection_px must be positive");
  if (max_iterations < 1) return InvalidField("pnp", "max_iterations must be at least 1");
  if (!(confidence > 0.0 && confidence < 1.0)) return InvalidField("pnp", "confidence must lie in (0, 1)");
  if (min_inliers < 4) return InvalidField("pnp", "min_inliers must be at least 4");
  return absl::OkStatus();
}

PnpResult PnpEstimator::Estimate(const std::vector<Eigen::Vector3d>& points_world, const std::vector<Eigen::Vector2d>& xy,
                                 double focal_px) const {
  PnpResult result;
  if (points_world.size() != xy.size() || static_cast<int>(xy.size()) < options_.min_inliers) {
    result.reason = absl::StrCat("too few map points in view (", xy.size(), " < ", options_.min_inliers, ")");
    return result;
  }
  std::vector<cv::Point3d> obj;
  std::vector<cv::Point2d> img;
  obj.reserve(xy.size());
  img.reserve(xy.size());
  for (size_t i = 0; i < xy.size(); ++i) {
    obj.emplace_back(points_world[i].x(), points_world[i].y(), points_world[i].z());
    img.emplace_back(xy[i].x(), xy[i].y());
  }
  const cv::Matx33d k_identity = cv::Matx33d::eye();
  cv::Mat rvec, tvec;
  std::vector<int> inliers;
  try {
    const bool ok = cv::solvePnPRansac(obj, img, k_identity, cv::noArray(), rvec, tvec, false, options_.max_iterations,
                                       static_cast<float>(options_.reprojection_px / focal_px), options_.confidence,
                                       inliers, cv::SOLVEPNP_AP3P);
    if (!ok || static_cast<int>(inliers.size()) < options_.min_inliers) {
      result.reason = absl::StrCat("PnP found ", inliers.size(), " inliers (< ", options_.min_inliers, ")");
      return result;
    }
    std::vector<cv::Point3d> obj_in;
    std::vector<cv::Point2d> img_in;
    for (int i : inliers) {
      obj_in.push_back(obj[i]);
      img_in.push_back(img[i]);
    }
    cv::solvePnPRefineLM(obj_in, img_in, k_identity, cv::noArray(), rvec, tvec);
  } catch (const cv::Exception& ex) {
    result.reason = absl::StrCat("PnP failed: ", ex.what());
    return result;
  }
  cv::Mat r_cv;
  cv::Rodrigues(rvec, r_cv);
  Eigen::Matrix3d r;
  Eigen::Vector3d t;
  cv::cv2eigen(r_cv, r);
  cv::cv2eigen(tvec, t);
  if (!r.allFinite() || !t.allFinite()) {
    result.reason = "PnP produced a non-finite pose";
    return result;
  }
  result.cam_from_world = Rigid3d(r, t);
  // Re-classify every correspondence against the refined pose.
  const double threshold = options_.reprojection_px / focal_px;
  for (size_t i = 0; i < xy.size(); ++i) {
    const Eigen::Vector3d x_cam = result.cam_from_world * points_world[i];
    if (x_cam.z() > 0.0 && (x_cam.hnormalized() - xy[i]).norm() <= threshold) result.inliers.push_back(static_cast<int>(i));
  }
  if (static_cast<int>(result.inliers.size()) < options_.min_inliers) {
    result.reason = absl::StrCat("refined PnP pose keeps ", result.inliers.size(), " inliers (< ", options_.min_inliers, ")");
    return result;
  }
  result.success = true;
  return result;
}

}  // namespace marrt
