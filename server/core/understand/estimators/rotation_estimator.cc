#include "server/core/understand/estimators/rotation_estimator.h"

#include <limits>

#include <glog/logging.h>
#include <Eigen/Geometry>
#include <Eigen/SVD>

namespace marrt {

bool AlignBearings(std::span<const Eigen::Vector3d> ref, std::span<const Eigen::Vector3d> cur,
                   Eigen::Matrix3d* cur_from_ref) {
  if (ref.size() != cur.size() || ref.size() < 2) return false;
  Eigen::Matrix3d correlation = Eigen::Matrix3d::Zero();
  for (size_t k = 0; k < ref.size(); ++k) correlation += cur[k].normalized() * ref[k].normalized().transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(correlation, Eigen::ComputeFullU | Eigen::ComputeFullV);
  // Two independent directions give two non-zero singular values; parallel bearings give one.
  // A copy: through a reference gcc 12 (-O3) thinks the SVD's values may be uninitialised.
  const Eigen::Vector3d sigma = svd.singularValues();  // NOLINT(performance-unnecessary-copy-initialization)
  if (!(sigma(1) > 1e-9 * sigma(0))) return false;
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0 ? -1.0 : 1.0;
  *cur_from_ref = svd.matrixU() * d * svd.matrixV().transpose();
  return cur_from_ref->allFinite();
}

RotationEstimator::RotationEstimator(std::span<const Eigen::Vector2d> ref, std::span<const Eigen::Vector2d> cur)
    : ref_(ref), cur_(cur) {
  CHECK_EQ(ref.size(), cur.size());
}

void RotationEstimator::Estimate(std::span<const int> sample, std::vector<Model>* models) const {
  CHECK_EQ(static_cast<int>(sample.size()), kMinSampleSize);
  models->clear();
  const Eigen::Vector3d ref[2] = {ref_[sample[0]].homogeneous(), ref_[sample[1]].homogeneous()};
  const Eigen::Vector3d cur[2] = {cur_[sample[0]].homogeneous(), cur_[sample[1]].homogeneous()};
  Model model;
  if (AlignBearings(ref, cur, &model.cur_from_ref)) models->push_back(model);
}

double RotationEstimator::SquaredResidual(const Model& model, int observation) const {
  const Eigen::Vector3d turned = model.cur_from_ref * ref_[observation].homogeneous();
  if (!(turned.z() > 1e-9)) return std::numeric_limits<double>::infinity();
  return (turned.hnormalized() - cur_[observation]).squaredNorm();
}

bool RotationEstimator::Refine(std::span<const int> inliers, Model* model) const {
  if (inliers.size() < static_cast<size_t>(kMinSampleSize)) return false;
  std::vector<Eigen::Vector3d> ref, cur;
  ref.reserve(inliers.size());
  cur.reserve(inliers.size());
  for (int i : inliers) {
    ref.push_back(ref_[i].homogeneous());
    cur.push_back(cur_[i].homogeneous());
  }
  Eigen::Matrix3d refined;
  if (!AlignBearings(ref, cur, &refined)) return false;
  model->cur_from_ref = refined;
  return true;
}

}  // namespace marrt
