#include "server/core/understand/pnp_estimator.h"

#include "absl/strings/str_cat.h"
#include "server/core/understand/estimators/absolute_pose_estimator.h"
#include "server/core/understand/estimators/correspondence_check.h"
#include "server/core/understand/robust_winner.h"
#include "server/core/util/field_error.h"

namespace marrt {

absl::Status PnpOptions::Check() const {
  if (!(reprojection_px > 0.0)) return InvalidField("pnp.reprojection_px", "must be positive");
  if (min_inliers < 4) return InvalidField("pnp.min_inliers", "must be at least 4");
  if (!(prior_min_inlier_ratio > 0.0 && prior_min_inlier_ratio <= 1.0)) {
    return InvalidField("pnp.prior_min_inlier_ratio", "must lie in (0, 1]");
  }
  return robust.Check();
}

PnpResult PnpEstimator::Estimate(const std::vector<Eigen::Vector3d>& points_world,
                                 const std::vector<Eigen::Vector2d>& xy, const CameraIntrinsics& camera,
                                 const std::optional<Rigid3d>& predicted) const {
  PnpResult result;
  if (points_world.size() != xy.size() || static_cast<int>(xy.size()) < options_.min_inliers) {
    result.reason = absl::StrCat("too few map points in view (", xy.size(), " < ", options_.min_inliers, ")");
    return result;
  }
  if (absl::Status st = CheckAbsolutePoseCorrespondences(points_world, xy, 4); !st.ok()) {
    result.reason = std::string(st.message());
    return result;
  }
  std::vector<Eigen::Vector2d> positions_px(xy.size());
  for (size_t i = 0; i < xy.size(); ++i) positions_px[i] = camera.NormalizedToPixel(xy[i]);
  const double focal = 0.5 * (camera.fx + camera.fy);
  const double threshold = options_.reprojection_px / focal;
  const AbsolutePoseEstimator estimator(points_world, xy, AbsolutePoseRefinerOptions{threshold, 25});
  int64_t prediction_tests = 0;  // residuals spent on a prediction that was not kept
  if (predicted && options_.use_prediction) {
    // The prediction as if it had won a robust run: scored on all, refined on its inliers.
    RobustOptions robust;
    robust.evaluator.cost = options_.robust.cost;
    robust.evaluator.inlier_threshold = threshold;
    robust.min_inliers = options_.min_inliers;
    RobustReport<Rigid3d> kept;
    FinalizeWinner(estimator, robust, HypothesisEvaluator(robust.evaluator), *predicted, &kept);
    const double needed = options_.prior_min_inlier_ratio * static_cast<double>(xy.size());
    if (kept.success && static_cast<double>(kept.inliers.size()) >= needed) {
      result.cam_from_world = kept.model;
      result.inliers = std::move(kept.inliers);
      result.tests = kept.final_tests;
      result.from_prediction = true;
      result.success = true;
      return result;
    }
    prediction_tests = kept.final_tests;
  }
  auto report = EstimateRobustly(estimator, options_.robust, threshold, positions_px, camera.width, camera.height);
  if (!report.ok()) {
    result.reason = std::string(report.status().message());
    return result;
  }
  result.tests = report->tests + prediction_tests;
  if (!report->success) {
    result.reason = absl::StrCat("PnP: ", report->reason);
    return result;
  }
  if (static_cast<int>(report->inliers.size()) < options_.min_inliers) {
    result.reason = absl::StrCat("PnP found ", report->inliers.size(), " inliers (< ", options_.min_inliers, ")");
    return result;
  }
  result.cam_from_world = report->model;
  result.inliers = std::move(report->inliers);
  result.success = true;
  return result;
}

}  // namespace marrt
