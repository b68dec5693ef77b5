#include "server/core/understand/pure_rotation_estimator.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "server/core/understand/estimators/rotation_estimator.h"
#include "server/core/util/field_error.h"

namespace marrt {

absl::Status PureRotationOptions::Check() const {
  if (!(reprojection_px > 0.0)) return InvalidField("rotation_only.reprojection_px", "must be positive");
  if (!(min_inlier_ratio > 0.0 && min_inlier_ratio <= 1.0)) {
    return InvalidField("rotation_only.min_inlier_ratio", "must lie in (0, 1]");
  }
  if (min_inliers < RotationEstimator::kMinSampleSize) {
    return InvalidField("rotation_only.min_inliers",
                        absl::StrCat("must be at least ", RotationEstimator::kMinSampleSize));
  }
  return PrefixField(robust.Check(), "rotation_only");
}

PureRotationResult PureRotationEstimator::Estimate(const std::vector<Eigen::Vector2d>& ref,
                                                   const std::vector<Eigen::Vector2d>& cur,
                                                   const CameraIntrinsics& camera) const {
  PureRotationResult result;
  if (ref.size() != cur.size() || static_cast<int>(ref.size()) < options_.min_inliers) {
    result.reason = absl::StrCat("too few tracks for a rotation (", ref.size(), " < ", options_.min_inliers, ")");
    return result;
  }
  std::vector<Eigen::Vector2d> positions_px(cur.size());
  for (size_t i = 0; i < cur.size(); ++i) positions_px[i] = camera.NormalizedToPixel(cur[i]);
  const double focal = 0.5 * (camera.fx + camera.fy);
  const double threshold = options_.reprojection_px / focal;
  const RotationEstimator estimator(ref, cur);
  auto report = EstimateRobustly(estimator, options_.robust, threshold, positions_px, camera.width, camera.height);
  if (!report.ok()) {
    result.reason = std::string(report.status().message());
    return result;
  }
  result.tests = report->tests;
  if (!report->success) {
    result.reason = absl::StrCat("rotation: ", report->reason);
    return result;
  }
  result.cur_from_ref = report->model.cur_from_ref;
  result.parallax_px.resize(ref.size());
  for (size_t i = 0; i < ref.size(); ++i) {
    result.parallax_px[i] = focal * std::sqrt(estimator.SquaredResidual(report->model, static_cast<int>(i)));
  }
  result.inliers = std::move(report->inliers);
  result.inlier_ratio = static_cast<double>(result.inliers.size()) / ref.size();
  if (static_cast<int>(result.inliers.size()) < options_.min_inliers ||
      result.inlier_ratio < options_.min_inlier_ratio) {
    result.reason = absl::StrCat("a rotation explains only ", result.inliers.size(), " of ", ref.size(),
                                 " tracks: the camera moved");
    return result;
  }
  result.success = true;
  return result;
}

}  // namespace marrt
