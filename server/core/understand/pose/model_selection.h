// E-versus-H model selection for the Pose Estimator (thesis 4.4.6, PosEst): decides whether two
// views are better explained by an essential matrix (general scene with parallax) or by a
// homography (a planar scene, or a pure rotation), so that planar scenes initialise through the
// homography instead of an ambiguous essential matrix.
//
// P. H. S. Torr, "Geometric motion segmentation and model selection", Phil. Trans. R. Soc. A 356,
// 1998: GRIC = Σ ρ(e_i²/σ²) + λ1·d·n + λ2·k, ρ(x) = min(x, λ3·(r − d)), with r = 4 (two image
// points per observation), d the model's dimension (3 for E, 2 for H), k its parameters (5 for E,
// 8 for H), λ1 = ln r, λ2 = ln(r·n), λ3 = 2. The lower score wins. e_i² is the squared Sampson
// distance for E and a quarter of the symmetric transfer error for H (both estimate the squared
// correction of the correspondence; estimators/residuals.h).
//
// Complexity: O(N).
#pragma once

#include <span>

#include <Eigen/Core>

namespace marrt {

enum class TwoViewModel { kEssential, kHomography };

const char* TwoViewModelName(TwoViewModel model);

// GRIC of a model over squared residuals (in the units of `sigma`, the noise standard deviation).
double Gric(std::span<const double> squared_residuals, double sigma, int model_dimension, int num_parameters);

struct ModelSelection {
  TwoViewModel model = TwoViewModel::kEssential;
  double gric_essential = 0.0;
  double gric_homography = 0.0;
};

// Scores E and H (cur ~ H·ref) on the correspondences (normalised coordinates) that are inliers
// of at least one of them (E's correction within `inlier_threshold`, H's within the same
// confidence, estimators/residuals.h), and picks one. Outliers of
// both carry no information on the model but would favour E (its ρ cap, λ3·(r − d) = 2, is
// lower than H's, 4), so that a planar scene with many outliers would pick E.
ModelSelection SelectTwoViewModel(const Eigen::Matrix3d& e, const Eigen::Matrix3d& h,
                                  std::span<const Eigen::Vector2d> ref, std::span<const Eigen::Vector2d> cur,
                                  double sigma, double inlier_threshold);

}  // namespace marrt
