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
                                  double sigma) {
  const size_t n = ref.size();
  std::vector<double> e_residuals(n), h_residuals(n);
  const Eigen::Matrix3d h_inv = h.inverse();
  for (size_t i = 0; i < n; ++i) {
    e_residuals[i] = SampsonSquaredError(e, ref[i], cur[i]);
    h_residuals[i] = 0.5 * SymmetricTransferSquaredError(h, h_inv, ref[i], cur[i]);
  }
  ModelSelection selection;
  selection.gric_essential = Gric(e_residuals, sigma, /*model_dimension=*/3, /*num_parameters=*/5);
  selection.gric_homography = Gric(h_residuals, sigma, /*model_dimension=*/2, /*num_parameters=*/8);
  selection.model =
      selection.gric_homography < selection.gric_essential ? TwoViewModel::kHomography : TwoViewModel::kEssential;
  return selection;
}

}  // namespace marrt
