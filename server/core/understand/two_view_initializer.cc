#include "server/core/understand/two_view_initializer.h"
#include "server/core/util/field_error.h"

#include <algorithm>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "absl/strings/str_cat.h"
#include "server/core/understand/relative_pose_refiner.h"
#include "server/core/understand/triangulation.h"

namespace marrt {

absl::Status TwoViewInitializerOptions::Check() const {
  if (!(ransac_threshold_px > 0.0)) return InvalidField("estimator.inlier_threshold_px", "must be positive");
  if (!(confidence > 0.0 && confidence < 1.0)) return InvalidField("initializer", "confidence must lie in (0, 1)");
  if (min_correspondences < 8) return InvalidField("initializer", "min_correspondences must be at least 8");
  if (min_inliers < 8) return InvalidField("initializer", "min_inliers must be at least 8");
  if (!(min_triangulated_ratio > 0.0 && min_triangulated_ratio <= 1.0)) {
    return InvalidField("initializer", "min_triangulated_ratio must lie in (0, 1]");
  }
  if (!(min_median_parallax_deg > 0.0)) return InvalidField("initializer", "min_median_parallax_deg must be positive");
  if (!(max_reprojection_px > 0.0)) return InvalidField("initializer", "max_reprojection_px must be positive");
  return absl::OkStatus();
}

TwoViewResult TwoViewInitializer::Initialize(const std::vector<Eigen::Vector2d>& ref,
                                             const std::vector<Eigen::Vector2d>& cur, double focal_px) const {
  TwoViewResult result;
  if (ref.size() != cur.size() || static_cast<int>(ref.size()) < options_.min_correspondences) {
    result.reason = absl::StrCat("too few correspondences (", ref.size(), " < ", options_.min_correspondences, ")");
    return result;
  }
  std::vector<cv::Point2d> p_ref, p_cur;
  p_ref.reserve(ref.size());
  p_cur.reserve(cur.size());
  for (size_t i = 0; i < ref.size(); ++i) {
    p_ref.emplace_back(ref[i].x(), ref[i].y());
    p_cur.emplace_back(cur[i].x(), cur[i].y());
  }
  cv::setRNGSeed(static_cast<int>(options_.seed & 0x7fffffff));
  cv::Mat inlier_mask;
  cv::Mat e;
  try {
    e = cv::findEssentialMat(p_ref, p_cur, 1.0, cv::Point2d(0, 0), cv::USAC_ACCURATE, options_.confidence,
                             options_.ransac_threshold_px / focal_px, inlier_mask);
  } catch (const cv::Exception& ex) {
    result.reason = absl::StrCat("essential matrix estimation failed: ", ex.what());
    return result;
  }
  if (e.rows != 3 || e.cols != 3) {
    result.reason = "no essential matrix (degenerate correspondences)";
    return result;
  }
  cv::Mat r_cv, t_cv;
  const int good = cv::recoverPose(e, p_ref, p_cur, r_cv, t_cv, 1.0, cv::Point2d(0, 0), inlier_mask);
  if (good < options_.min_inliers) {
    result.reason = absl::StrCat("too few inliers in front of both cameras (", good, " < ", options_.min_inliers, ")");
    return result;
  }
  Eigen::Matrix3d r;
  Eigen::Vector3d t;
  cv::cv2eigen(r_cv, r);
  cv::cv2eigen(t_cv, t);
  const Rigid3d ref_from_ref;  // identity: the reference camera is the world
  Rigid3d cur_from_ref(r, t.normalized());

  // Polish the minimal solution on all its inliers, then re-classify with the refined model.
  std::vector<Eigen::Vector2d> in_ref, in_cur;
  for (size_t i = 0; i < ref.size(); ++i) {
    if (!inlier_mask.at<unsigned char>(static_cast<int>(i))) continue;
    in_ref.push_back(ref[i]);
    in_cur.push_back(cur[i]);
  }
  RelativePoseRefinerOptions refiner;
  refiner.loss_scale = options_.ransac_threshold_px / focal_px;
  RefineRelativePose(in_ref, in_cur, refiner, &cur_from_ref);
  const double threshold = options_.ransac_threshold_px / focal_px;
  for (size_t i = 0; i < ref.size(); ++i) {
    inlier_mask.at<unsigned char>(static_cast<int>(i)) = SampsonError(cur_from_ref, ref[i], cur[i]) <= threshold;
  }

  TriangulationChecks checks;
  checks.min_parallax_deg = 0.0;  // judged on the median below
  checks.max_reprojection_norm = options_.max_reprojection_px / focal_px;
  std::vector<double> parallax;
  for (size_t i = 0; i < ref.size(); ++i) {
    if (!inlier_mask.at<unsigned char>(static_cast<int>(i))) continue;
    const auto x = TriangulateChecked(ref_from_ref, cur_from_ref, ref[i], cur[i], checks);
    if (!x) continue;
    result.point_indices.push_back(static_cast<int>(i));
    result.points_ref.push_back(*x);
    parallax.push_back(ParallaxAngleDeg(ref_from_ref, cur_from_ref, *x));
  }
  const int triangulated = static_cast<int>(result.points_ref.size());
  result.inliers = cv::countNonZero(inlier_mask);
  if (triangulated < options_.min_inliers || triangulated < options_.min_triangulated_ratio * result.inliers) {
    result.reason = absl::StrCat("only ", triangulated, " of ", result.inliers, " inliers triangulate well");
    return result;
  }
  std::nth_element(parallax.begin(), parallax.begin() + parallax.size() / 2, parallax.end());
  result.median_parallax_deg = parallax[parallax.size() / 2];
  if (result.median_parallax_deg < options_.min_median_parallax_deg) {
    result.reason = absl::StrCat("median parallax ", result.median_parallax_deg, " deg < ",
                                 options_.min_median_parallax_deg, " deg (rotation-only or too small motion)");
    return result;
  }
  result.cur_from_ref = cur_from_ref;
  result.success = true;
  return result;
}

}  // namespace marrt
