#include "server/core/understand/two_view_initializer.h"

#include <algorithm>
#include <cmath>
#include <functional>

#include "absl/strings/str_cat.h"
#include "server/core/understand/estimators/correspondence_check.h"
#include "server/core/understand/estimators/essential_estimator.h"
#include "server/core/understand/estimators/homography_estimator.h"
#include "server/core/understand/pose/pose_estimator.h"
#include "server/core/util/field_error.h"

namespace marrt {

absl::Status TwoViewInitializerOptions::Check() const {
  if (!(ransac_threshold_px > 0.0)) return InvalidField("estimator.inlier_threshold_px", "must be positive");
  if (min_correspondences < 8) return InvalidField("initializer.min_correspondences", "must be at least 8");
  if (min_inliers < 8) return InvalidField("initializer.min_inliers", "must be at least 8");
  if (!(min_parallax_deg > 0.0)) return InvalidField("initializer.min_parallax_deg", "must be positive");
  if (!(min_parallax_px >= 0.0)) return InvalidField("initializer.min_parallax_px", "must not be negative");
  if (!(max_reprojection_px > 0.0)) return InvalidField("initializer.max_reprojection_px", "must be positive");
  return robust.Check();
}

double TwoViewInitializerOptions::MinParallaxDeg(double focal_px) const {
  return std::max(min_parallax_deg, std::atan(min_parallax_px / focal_px) * 180.0 / M_PI);
}

double TwoViewInitializer::MinParallaxPx(double focal_px) const {
  return focal_px * std::tan(options_.MinParallaxDeg(focal_px) * M_PI / 180.0);
}

double TwoViewInitializer::JudgedParallax(std::vector<double> parallax) {
  const size_t rank = std::min<size_t>(PoseEstimatorOptions().parallax_rank, parallax.size() / 2);
  if (rank == 0) return 0.0;
  std::nth_element(parallax.begin(), parallax.begin() + (rank - 1), parallax.end(), std::greater<>());
  return parallax[rank - 1];
}

TwoViewResult TwoViewInitializer::Initialize(const std::vector<Eigen::Vector2d>& ref,
                                             const std::vector<Eigen::Vector2d>& cur,
                                             const CameraIntrinsics& camera) const {
  TwoViewResult result;
  if (ref.size() != cur.size() || static_cast<int>(ref.size()) < options_.min_correspondences) {
    result.reason = absl::StrCat("too few correspondences (", ref.size(), " < ", options_.min_correspondences, ")");
    return result;
  }
  if (absl::Status st = CheckTwoViewCorrespondences(ref, cur, EssentialEstimator::kMinSampleSize); !st.ok()) {
    result.reason = std::string(st.message());
    return result;
  }
  const double focal = 0.5 * (camera.fx + camera.fy);
  const double threshold = options_.ransac_threshold_px / focal;
  std::vector<Eigen::Vector2d> positions_px(cur.size());
  for (size_t i = 0; i < cur.size(); ++i) positions_px[i] = camera.NormalizedToPixel(cur[i]);

  const EssentialEstimator essential(ref, cur, RelativePoseRefinerOptions{threshold, 25});
  auto e = EstimateRobustly(essential, options_.robust, threshold, positions_px, camera.width, camera.height);
  // The symmetric transfer error is about four times the squared correction: twice the bound.
  const HomographyEstimator homography(ref, cur);
  auto h = EstimateRobustly(homography, options_.robust, 2.0 * threshold, positions_px, camera.width, camera.height);
  if (!e.ok() || !h.ok()) {
    result.reason = std::string((!e.ok() ? e.status() : h.status()).message());
    return result;
  }
  result.tests = e->tests + h->tests;

  PoseEstimatorOptions pose_options;
  pose_options.inlier_threshold = threshold;
  pose_options.noise_sigma = 0.5 * threshold;
  pose_options.min_inliers = options_.min_inliers;
  pose_options.max_reprojection = options_.max_reprojection_px / focal;
  pose_options.min_parallax_deg = options_.MinParallaxDeg(focal);
  const PoseEstimator pose_estimator(pose_options);
  absl::StatusOr<TwoViewPose> pose;
  if (e->success && h->success) {
    pose = pose_estimator.FromBest(e->model, h->model.cur_from_ref, ref, cur);
  } else if (e->success) {
    pose = pose_estimator.FromEssential(e->model, ref, cur);
  } else if (h->success) {
    pose = pose_estimator.FromHomography(h->model.cur_from_ref, ref, cur);
  } else {
    result.reason = absl::StrCat("no model: ", e->reason);
    return result;
  }
  if (!pose.ok()) {
    result.reason = std::string(pose.status().message());
    return result;
  }
  result.cur_from_ref = pose->cur_from_ref;
  result.planar = pose->model == TwoViewModel::kHomography;
  result.inliers = static_cast<int>(pose->inliers.size());
  result.parallax_deg = pose->parallax_deg;
  result.point_indices = std::move(pose->point_indices);
  result.points_ref = std::move(pose->points_ref);
  if (static_cast<int>(result.points_ref.size()) < options_.min_inliers) {
    result.reason =
        absl::StrCat("only ", result.points_ref.size(), " points triangulate well (< ", options_.min_inliers, ")");
    return result;
  }
  result.success = true;
  return result;
}

}  // namespace marrt
