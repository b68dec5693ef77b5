#include "server/core/understand/estimators/homography_estimator.h"

#include <array>
#include <cmath>
#include "server/core/understand/estimators/sample_gather.h"

#include <glog/logging.h>
#include <Eigen/LU>

#include "server/core/understand/estimators/residuals.h"
#include "server/core/understand/solvers/homography_4pt.h"

namespace marrt {

bool HomographyModel::FromMatrix(const Eigen::Matrix3d& cur_from_ref, HomographyModel* model) {
  Eigen::Matrix3d inverse;
  bool invertible = false;
  cur_from_ref.computeInverseWithCheck(inverse, invertible, 1e-12 * std::pow(cur_from_ref.norm(), 3));
  if (!invertible || !inverse.allFinite()) return false;
  model->cur_from_ref = cur_from_ref;
  model->ref_from_cur = inverse;
  return true;
}

HomographyEstimator::HomographyEstimator(std::span<const Eigen::Vector2d> ref, std::span<const Eigen::Vector2d> cur)
    : ref_(ref), cur_(cur) {
  CHECK_EQ(ref.size(), cur.size());
}

void HomographyEstimator::Estimate(std::span<const int> sample, std::vector<Model>* models) const {
  CHECK_EQ(static_cast<int>(sample.size()), kMinSampleSize);
  const auto x1 = GatherSample<kMinSampleSize>(sample, ref_);
  const auto x2 = GatherSample<kMinSampleSize>(sample, cur_);
  models->clear();
  Eigen::Matrix3d h;
  HomographyModel model;
  if (SolveHomography4pt(x1, x2, &h) && HomographyModel::FromMatrix(h, &model)) models->push_back(model);
}

double HomographyEstimator::SquaredResidual(const Model& h, int observation) const {
  return SymmetricTransferSquaredError(h.cur_from_ref, h.ref_from_cur, ref_[observation], cur_[observation]);
}

bool HomographyEstimator::Refine(std::span<const int> inliers, Model* h) const {
  if (inliers.size() < static_cast<size_t>(kMinSampleSize)) return false;
  std::vector<Eigen::Vector2d> x1, x2;
  x1.reserve(inliers.size());
  x2.reserve(inliers.size());
  for (int i : inliers) {
    x1.push_back(ref_[i]);
    x2.push_back(cur_[i]);
  }
  Eigen::Matrix3d refined;
  HomographyModel model;
  if (!SolveHomography4pt(x1, x2, &refined) || !HomographyModel::FromMatrix(refined, &model)) return false;
  *h = model;
  return true;
}

}  // namespace marrt
