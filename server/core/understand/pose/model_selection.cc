#include "server/core/understand/pose/model_selection.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/LU>

#include "server/core/understand/estimators/residuals.h"

namespace marrt {

const char* TwoViewModelName(TwoViewModel model) {
  return model == TwoViewModel::kEssential ? "essential" : "homography";
}

double Gric(std::span<const double> squared_residuals, double sigma, int model_dimension, int num_parameters) {
  constexpr double kR = 4.0, kLambda3 = 2.0;
  const double n = static_cast<double>(squared_residuals.size());
  const double cap = kLambda3 * (kR - model_dimension);
  const double inv_var = 1.0 / (sigma * sigma);
  double sum = 0.0;
  for (double e2 : squared_residuals) sum += std::min(e2 * inv_var, cap);
  return sum + std::log(kR) * model_dimension * n + std::log(kR * n) * num_parameters;
}

ModelSelection SelectTwoViewModel(const Eigen::Matrix3d& e, const Eigen::Matrix3d& h,
                                  std::span<const Eigen::Vector2d> ref, std::span<const Eigen::Vector2d> cur,
                                  double sigma, double inlier_threshold) {
  const double threshold2 = inlier_threshold * inlier_threshold;
  std::vector<double> e_residuals, h_residuals;
  e_residuals.reserve(ref.size());
  h_residuals.reserve(ref.size());
  const Eigen::Matrix3d h_inv = h.inverse();
  for (size_t i = 0; i < ref.size(); ++i) {
    const double re = SampsonSquaredError(e, ref[i], cur[i]);
    const double rh = HomographyCorrectionSquaredError(h, h_inv, ref[i], cur[i]);
    if (re > threshold2 && rh > kHomographyThresholdScale2 * threshold2) continue;
    e_residuals.push_back(re);
    h_residuals.push_back(rh);
  }
  ModelSelection selection;
  selection.gric_essential = Gric(e_residuals, sigma, /*model_dimension=*/3, /*num_parameters=*/5);
  selection.gric_homography = Gric(h_residuals, sigma, /*model_dimension=*/2, /*num_parameters=*/8);
  selection.model =
      selection.gric_homography < selection.gric_essential ? TwoViewModel::kHomography : TwoViewModel::kEssential;
  return selection;
}

}  // namespace marrt
