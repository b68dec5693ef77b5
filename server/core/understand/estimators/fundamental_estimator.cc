#include "server/core/understand/estimators/fundamental_estimator.h"

#include <array>
#include "server/core/understand/estimators/sample_gather.h"

#include <glog/logging.h>

#include "server/core/understand/estimators/residuals.h"
#include "server/core/understand/solvers/fundamental_8pt.h"

namespace marrt {

FundamentalEstimator::FundamentalEstimator(std::span<const Eigen::Vector2d> ref, std::span<const Eigen::Vector2d> cur)
    : ref_(ref), cur_(cur) {
  CHECK_EQ(ref.size(), cur.size());
}

void FundamentalEstimator::Estimate(std::span<const int> sample, std::vector<Model>* models) const {
  CHECK_EQ(static_cast<int>(sample.size()), kMinSampleSize);
  const auto x1 = GatherSample<kMinSampleSize>(sample, ref_);
  const auto x2 = GatherSample<kMinSampleSize>(sample, cur_);
  models->clear();
  Eigen::Matrix3d f;
  if (SolveFundamental8pt(x1, x2, &f)) models->push_back(f);
}

double FundamentalEstimator::SquaredResidual(const Model& f, int observation) const {
  return SampsonSquaredError(f, ref_[observation], cur_[observation]);
}

bool FundamentalEstimator::Refine(std::span<const int> inliers, Model* f) const {
  if (inliers.size() < static_cast<size_t>(kMinSampleSize)) return false;
  std::vector<Eigen::Vector2d> x1, x2;
  x1.reserve(inliers.size());
  x2.reserve(inliers.size());
  for (int i : inliers) {
    x1.push_back(ref_[i]);
    x2.push_back(cur_[i]);
  }
  Eigen::Matrix3d refined;
  if (!SolveFundamental8pt(x1, x2, &refined)) return false;
  *f = refined;
  return true;
}

}  // namespace marrt
