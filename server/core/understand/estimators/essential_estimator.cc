#include "server/core/understand/estimators/essential_estimator.h"

#include <array>
#include "server/core/understand/estimators/sample_gather.h"

#include <glog/logging.h>

#include "server/core/understand/estimators/residuals.h"
#include "server/core/understand/pose/essential_decomposition.h"
#include "server/core/understand/pose/homography_decomposition.h"
#include "server/core/understand/solvers/essential_5pt.h"
#include "server/core/understand/solvers/essential_matrix.h"
#include "server/core/understand/solvers/fundamental_8pt.h"
#include "server/core/understand/solvers/homography_4pt.h"

namespace marrt {

EssentialEstimator::EssentialEstimator(std::span<const Eigen::Vector2d> ref, std::span<const Eigen::Vector2d> cur,
                                       const RelativePoseRefinerOptions& refiner)
    : ref_(ref), cur_(cur), refiner_(refiner) {
  CHECK_EQ(ref.size(), cur.size());
}

void EssentialEstimator::Estimate(std::span<const int> sample, int generator, std::vector<Model>* models) const {
  models->clear();
  if (static_cast<int>(sample.size()) < SampleSize(generator)) return;
  if (generator == kFivePoint) {
    const auto x1 = GatherSampleHomogeneous<5>(sample, ref_);
    const auto x2 = GatherSampleHomogeneous<5>(sample, cur_);
    Essential5ptSolutions solutions;
    const int n = SolveEssential5pt(x1, x2, &solutions);
    models->assign(solutions.begin(), solutions.begin() + n);
  } else if (generator == kEightPoint) {
    const auto x1 = GatherSample<8>(sample, ref_);
    const auto x2 = GatherSample<8>(sample, cur_);
    Eigen::Matrix3d e;
    if (SolveEssential8pt(x1, x2, &e)) models->push_back(e);
  } else if (generator == kHomography) {
    const auto x1 = GatherSample<4>(sample, ref_);
    const auto x2 = GatherSample<4>(sample, cur_);
    Eigen::Matrix3d h;
    if (!SolveHomography4pt(x1, x2, &h)) return;
    const std::array<int, 4> local = {0, 1, 2, 3};
    std::array<PlanarMotion, kMaxHomographyDecompositions> motions;
    const int n = DecomposeHomography(OrientHomography(h, x1, x2, local), &motions);
    // (R, t, n) and (R, −t, −n) give the same E up to sign: keep one of each pair.
    for (int k = 0; k < n; k += 2) {
      if (motions[k].cur_from_ref.translation.squaredNorm() == 0.0) continue;  // pure rotation
      Rigid3d cur_from_ref = motions[k].cur_from_ref;
      cur_from_ref.translation.normalize();
      models->push_back(EssentialFromRelativePose(cur_from_ref));
    }
  }
}

double EssentialEstimator::SquaredResidual(const Model& e, int observation) const {
  return SampsonSquaredError(e, ref_[observation], cur_[observation]);
}

bool EssentialEstimator::Refine(std::span<const int> inliers, Model* e) const {
  if (inliers.size() < 6) return false;
  // Which of E's four poses: a few dozen points settle it.
  const CheiralityVote vote = SelectPoseByCheirality(*e, ref_, cur_, inliers, /*max_points=*/64);
  if (vote.in_front == 0) return false;
  std::vector<Eigen::Vector2d> in_ref, in_cur;
  in_ref.reserve(inliers.size());
  in_cur.reserve(inliers.size());
  for (int i : inliers) {
    in_ref.push_back(ref_[i]);
    in_cur.push_back(cur_[i]);
  }
  Rigid3d cur_from_ref = vote.cur_from_ref;
  if (!RefineRelativePose(in_ref, in_cur, refiner_, &cur_from_ref)) return false;
  *e = EssentialFromRelativePose(cur_from_ref);
  return true;
}

}  // namespace marrt
