#include "server/core/understand/pose/pose_estimator.h"

#include <algorithm>
#include <cmath>

#include <glog/logging.h>
#include <Eigen/SVD>

#include "absl/strings/cord.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "server/core/understand/estimators/correspondence_check.h"
#include "server/core/understand/estimators/homography_estimator.h"
#include "server/core/understand/estimators/residuals.h"
#include "server/core/understand/pose/essential_decomposition.h"
#include "server/core/understand/pose/homography_decomposition.h"
#include "server/core/understand/ransac.h"
#include "server/core/understand/solvers/homography_4pt.h"
#include "server/core/understand/triangulation.h"
#include "server/core/util/field_error.h"

namespace marrt {
namespace {

absl::Status Degenerate(absl::string_view field, absl::string_view message) {
  return FieldError(absl::StatusCode::kFailedPrecondition, field, message);
}

absl::Status CheckModel(const Eigen::Matrix3d& m, absl::string_view field) {
  if (!m.allFinite()) return InvalidField(field, "has non-finite entries");
  if (!(m.norm() > 0.0)) return InvalidField(field, "is zero");
  return absl::OkStatus();
}

// A homography and the correspondences among `indices` it explains (squared correction within
// `h_threshold2`), refitted by least squares (DLT) on those while that explains more, at most
// `rounds` times: a robust winner was chosen on a 4-point sample, and a fit to E's inliers may
// have followed a few off-plane points.
struct HomographyFit {
  HomographyModel model;
  std::vector<int> inliers;
};

HomographyFit FitHomography(const HomographyModel& start, std::span<const Eigen::Vector2d> ref,
                            std::span<const Eigen::Vector2d> cur, std::span<const int> indices, double h_threshold2,
                            int rounds) {
  const auto inliers_of = [&](const HomographyModel& m) {
    std::vector<int> inliers;
    for (int i : indices) {
      if (HomographyCorrectionSquaredError(m.cur_from_ref, m.ref_from_cur, ref[i], cur[i]) <= h_threshold2) {
        inliers.push_back(i);
      }
    }
    return inliers;
  };
  HomographyFit fit{start, inliers_of(start)};
  for (int round = 0; round < rounds && fit.inliers.size() >= 4; ++round) {
    std::vector<Eigen::Vector2d> in_ref, in_cur;
    for (int i : fit.inliers) in_ref.push_back(ref[i]), in_cur.push_back(cur[i]);
    Eigen::Matrix3d h;
    HomographyModel model;
    if (!SolveHomography4pt(in_ref, in_cur, &h) || !HomographyModel::FromMatrix(h, &model)) break;
    std::vector<int> inliers = inliers_of(model);
    if (inliers.size() < fit.inliers.size()) break;
    const bool same = inliers == fit.inliers;
    fit = HomographyFit{model, std::move(inliers)};
    if (same) break;
  }
  return fit;
}

std::vector<int> AllIndices(size_t n) {
  std::vector<int> all(n);
  for (size_t i = 0; i < n; ++i) all[i] = static_cast<int>(i);
  return all;
}

// How many of E's inliers a homography explains: the better of `given` (refitted on them) and a
// homography found among them by RANSAC (then refitted). A least-squares fit to all of them is
// not enough: on a plane the five-point winner is one of a two-parameter family that all explain
// the plane, and it is the one that also catches the most outliers, so E's inliers hold a few
// gross outliers that would drag a DLT fit off the plane.
HomographyFit ExplainedByHomography(std::span<const Eigen::Vector2d> ref, std::span<const Eigen::Vector2d> cur,
                                    std::span<const int> indices, const Eigen::Matrix3d* given, double threshold2) {
  const double h_threshold2 = kHomographyThresholdScale2 * threshold2;
  HomographyFit best;
  HomographyModel model;
  if (given != nullptr && HomographyModel::FromMatrix(*given, &model)) {
    best = FitHomography(model, ref, cur, indices, h_threshold2, 2);
  }
  std::vector<Eigen::Vector2d> in_ref, in_cur;
  for (int i : indices) in_ref.push_back(ref[i]), in_cur.push_back(cur[i]);
  if (in_ref.size() < 4) return best;
  RansacOptions ransac;
  // The symmetric transfer error bound matching the correction bound (residuals.h).
  ransac.robust.evaluator.inlier_threshold = 2.0 * std::sqrt(h_threshold2);
  ransac.robust.refine = false;  // FitHomography refits below
  ransac.robust.seed = 1;        // deterministic
  // The homography matters only when it explains most of E's inliers (below, the rest must still
  // outnumber chance): at 70% of them on the plane, 32 samples find it with 99.9% confidence.
  ransac.max_iterations = 32;
  const HomographyEstimator estimator(in_ref, in_cur);
  const absl::StatusOr<RobustReport<HomographyModel>> found = Ransac<HomographyEstimator>(ransac).Estimate(estimator);
  if (found.ok() && found->success) {
    HomographyFit fit = FitHomography(found->model, ref, cur, indices, h_threshold2, 2);
    if (fit.inliers.size() > best.inliers.size()) best = std::move(fit);
  }
  return best;
}

// The count of observations that a random correspondence reaches in the band of the best of a
// two-parameter family of epipolar geometries with probability below `tail`: the correspondences
// off the plane that a five-point winner on a plane catches by chance. A random current position
// falls within `threshold` of a given epipolar line (Sampson: about √2·threshold in that image)
// with probability band ≈ 2·√2·threshold·diagonal / area over the points' bounding box; the count
// among `candidates` such points is Poisson(λ = band·candidates), and the winner is the best of
// many hypotheses, so only a count with a tail below `tail` is taken as real structure.
int ChanceOffPlaneSupport(std::span<const Eigen::Vector2d> cur, int candidates, double threshold, double tail) {
  Eigen::Vector2d lo = cur[0], hi = cur[0];
  for (const Eigen::Vector2d& c : cur) lo = lo.cwiseMin(c), hi = hi.cwiseMax(c);
  const Eigen::Vector2d extent = hi - lo;
  const double area = extent.x() * extent.y();
  if (!(area > 0.0)) return candidates;
  const double band = std::min(1.0, 2.0 * M_SQRT2 * threshold * extent.norm() / area);
  const double lambda = band * candidates;
  // Smallest k with P(X >= k) < tail: accumulate P(X = j) until the rest falls below it.
  double term = std::exp(-lambda), below = 0.0;
  int k = 0;
  for (; k <= candidates && 1.0 - below >= tail; ++k) {
    below += term;
    term *= lambda / (k + 1);
  }
  return k;
}

}  // namespace

absl::Status PoseEstimatorOptions::Check() const {
  if (!(inlier_threshold > 0.0)) return InvalidField("pose_estimator.inlier_threshold", "must be positive");
  if (!(noise_sigma > 0.0)) return InvalidField("pose_estimator.noise_sigma", "must be positive");
  if (min_inliers < 5) return InvalidField("pose_estimator.min_inliers", "must be at least 5");
  if (!(min_in_front_ratio > 0.0 && min_in_front_ratio <= 1.0)) {
    return InvalidField("pose_estimator.min_in_front_ratio", "must lie in (0, 1]");
  }
  if (!(max_ambiguity >= 0.0 && max_ambiguity < 1.0)) {
    return InvalidField("pose_estimator.max_ambiguity", "must lie in [0, 1)");
  }
  if (!(min_refuting_ratio >= 0.0 && min_refuting_ratio <= 1.0)) {
    return InvalidField("pose_estimator.min_refuting_ratio", "must lie in [0, 1]");
  }
  if (!(max_planar_ratio > 0.0 && max_planar_ratio <= 1.0)) {
    return InvalidField("pose_estimator.max_planar_ratio", "must lie in (0, 1]");
  }
  if (!(off_plane_chance > 0.0 && off_plane_chance < 1.0)) {
    return InvalidField("pose_estimator.off_plane_chance", "must lie in (0, 1)");
  }
  if (!(max_reprojection > 0.0)) return InvalidField("pose_estimator.max_reprojection", "must be positive");
  if (parallax_rank < 1) return InvalidField("pose_estimator.parallax_rank", "must be at least 1");
  if (!(min_parallax_deg >= 0.0)) {
    return InvalidField("pose_estimator.min_parallax_deg", "must not be negative");
  }
  return absl::OkStatus();
}

PoseEstimator::PoseEstimator(const PoseEstimatorOptions& options) : options_(options) {
  const absl::Status status = options.Check();
  CHECK(status.ok()) << status;
}

absl::StatusOr<TwoViewPose> PoseEstimator::FromEssential(const Eigen::Matrix3d& e, std::span<const Eigen::Vector2d> ref,
                                                         std::span<const Eigen::Vector2d> cur) const {
  return EssentialPose(e, ref, cur, /*planar_fallback=*/nullptr);
}

absl::StatusOr<TwoViewPose> PoseEstimator::EssentialPose(const Eigen::Matrix3d& e, std::span<const Eigen::Vector2d> ref,
                                                         std::span<const Eigen::Vector2d> cur,
                                                         const Eigen::Matrix3d* planar_fallback) const {
  if (absl::Status s = CheckTwoViewCorrespondences(ref, cur, 5); !s.ok()) return s;
  if (absl::Status s = CheckModel(e, "essential"); !s.ok()) return s;
  const Eigen::Vector3d sigma = Eigen::JacobiSVD<Eigen::Matrix3d>(e).singularValues();
  if (sigma(1) < 0.5 * sigma(0) || sigma(2) > 0.1 * sigma(0)) {
    return InvalidField("essential", absl::StrFormat("is not an essential matrix (singular values %.3g, %.3g, %.3g)",
                                                     sigma(0), sigma(1), sigma(2)));
  }
  const double threshold2 = options_.inlier_threshold * options_.inlier_threshold;
  TwoViewPose pose;
  pose.model = TwoViewModel::kEssential;
  for (size_t i = 0; i < ref.size(); ++i) {
    if (SampsonSquaredError(e, ref[i], cur[i]) <= threshold2) pose.inliers.push_back(static_cast<int>(i));
  }
  const int num_inliers = static_cast<int>(pose.inliers.size());
  if (num_inliers < options_.min_inliers) {
    return Degenerate("essential", absl::StrCat(num_inliers, " of ", ref.size(), " correspondences are inliers, ",
                                                options_.min_inliers, " needed"));
  }
  // Five-point solutions from coplanar points (or a pure rotation) come in ambiguous pairs.
  const HomographyFit plane = ExplainedByHomography(ref, cur, pose.inliers, planar_fallback, threshold2);
  const int explained = static_cast<int>(plane.inliers.size());
  // Off the plane: E's inliers that the homography does not explain even at twice the bound (a
  // tight threshold leaves noisy points of the plane inside E's one-sided band but outside H's).
  const double loose2 = 4.0 * kHomographyThresholdScale2 * threshold2;
  int near_plane = 0;
  for (int i : pose.inliers) {
    near_plane +=
        HomographyCorrectionSquaredError(plane.model.cur_from_ref, plane.model.ref_from_cur, ref[i], cur[i]) <= loose2;
  }
  const int off_plane = explained >= 4 ? num_inliers - std::max(explained, near_plane) : num_inliers;
  const int chance = ChanceOffPlaneSupport(cur, static_cast<int>(ref.size()) - explained, options_.inlier_threshold,
                                           options_.off_plane_chance);
  if (explained >= options_.max_planar_ratio * num_inliers || (explained >= 4 && off_plane < chance)) {
    if (planar_fallback != nullptr) return FromHomography(*planar_fallback, ref, cur);
    return Degenerate("correspondences",
                      absl::StrCat("a homography explains ", explained, " of the ", num_inliers, " inliers and the ",
                                   off_plane, " others are no more than chance gives (", chance,
                                   "): the points are coplanar or the motion is a pure rotation, which "
                                   "leaves the essential matrix ambiguous (use the homography model)"));
  }
  const CheiralityVote vote = SelectPoseByCheirality(e, ref, cur, pose.inliers, /*max_points=*/256);
  if (vote.in_front < options_.min_in_front_ratio * vote.tested) {
    return Degenerate("essential", absl::StrCat("no decomposition puts the inliers in front of both cameras (best: ",
                                                vote.in_front, " of ", vote.tested, ")"));
  }
  pose.cur_from_ref = vote.cur_from_ref;
  if (absl::Status s = Triangulate(ref, cur, &pose); !s.ok()) return s;
  if (vote.second > options_.max_ambiguity * vote.in_front) {
    return Degenerate("essential", absl::StrCat("ambiguous decomposition: ", vote.in_front, " and ", vote.second,
                                                " points in front for the two best candidates"));
  }
  return pose;
}

absl::StatusOr<TwoViewPose> PoseEstimator::FromHomography(const Eigen::Matrix3d& h,
                                                          std::span<const Eigen::Vector2d> ref,
                                                          std::span<const Eigen::Vector2d> cur) const {
  if (absl::Status s = CheckTwoViewCorrespondences(ref, cur, 4); !s.ok()) return s;
  if (absl::Status s = CheckModel(h, "homography"); !s.ok()) return s;
  HomographyModel model;
  if (!HomographyModel::FromMatrix(h, &model)) return InvalidField("homography", "is singular");
  const double h_threshold2 = kHomographyThresholdScale2 * options_.inlier_threshold * options_.inlier_threshold;
  HomographyFit fit = FitHomography(model, ref, cur, AllIndices(ref.size()), h_threshold2, /*rounds=*/2);
  TwoViewPose pose;
  pose.model = TwoViewModel::kHomography;
  pose.inliers = std::move(fit.inliers);
  const int num_inliers = static_cast<int>(pose.inliers.size());
  if (num_inliers < options_.min_inliers) {
    return Degenerate("homography", absl::StrCat(num_inliers, " of ", ref.size(), " correspondences are inliers, ",
                                                 options_.min_inliers, " needed"));
  }
  const PlanarMotionVote vote = SelectPlanarMotion(fit.model.cur_from_ref, ref, cur, pose.inliers);
  if (vote.candidates == 0) return Degenerate("homography", "does not decompose into a planar motion");
  const double baseline = vote.motion.cur_from_ref.translation.norm();  // in plane-distance units
  if (vote.motion.normal_ref.isZero() || !(baseline > 1e-9)) {
    return Degenerate("correspondences", "pure rotation: the homography has no translation to triangulate from");
  }
  if (vote.in_front < options_.min_in_front_ratio * num_inliers) {
    return Degenerate("homography", absl::StrCat("no decomposition puts the inliers in front of both cameras (best: ",
                                                 vote.in_front, " of ", num_inliers, ")"));
  }
  pose.cur_from_ref = Rigid3d(vote.motion.cur_from_ref.rotation, vote.motion.cur_from_ref.translation / baseline);
  pose.plane_normal_ref = vote.motion.normal_ref;
  pose.plane_distance = 1.0 / baseline;
  // Parallax first: a (near) pure rotation makes every decomposition look alike.
  if (absl::Status s = Triangulate(ref, cur, &pose); !s.ok()) return s;
  if (vote.in_front - vote.second < std::max(3.0, options_.min_refuting_ratio * num_inliers)) {
    return Degenerate("homography",
                      absl::StrCat("two decompositions are physically valid (", vote.in_front, " and ", vote.second,
                                   " points in front): the planar motion is ambiguous from these two views"));
  }
  return pose;
}

absl::StatusOr<TwoViewPose> PoseEstimator::FromBest(const Eigen::Matrix3d& e, const Eigen::Matrix3d& h,
                                                    std::span<const Eigen::Vector2d> ref,
                                                    std::span<const Eigen::Vector2d> cur) const {
  if (absl::Status s = CheckTwoViewCorrespondences(ref, cur, 5); !s.ok()) return s;
  if (absl::Status s = CheckModel(e, "essential"); !s.ok()) return s;
  if (absl::Status s = CheckModel(h, "homography"); !s.ok()) return s;
  HomographyModel h_model;
  if (!HomographyModel::FromMatrix(h, &h_model)) return InvalidField("homography", "is singular");
  // Score H at its best: refitted on its inliers, as FromHomography would use it.
  const double h_threshold2 = kHomographyThresholdScale2 * options_.inlier_threshold * options_.inlier_threshold;
  const Eigen::Matrix3d h_fit =
      FitHomography(h_model, ref, cur, AllIndices(ref.size()), h_threshold2, /*rounds=*/2).model.cur_from_ref;
  const ModelSelection selection =
      SelectTwoViewModel(e, h_fit, ref, cur, options_.noise_sigma, options_.inlier_threshold);
  absl::StatusOr<TwoViewPose> pose = selection.model == TwoViewModel::kEssential
                                         ? EssentialPose(e, ref, cur, /*planar_fallback=*/&h_fit)
                                         : FromHomography(h_fit, ref, cur);
  if (!pose.ok()) {
    // The message still starts with the field of the path that failed; the payload is kept.
    absl::Status status(
        pose.status().code(),
        absl::StrFormat("%s (model selection: GRIC E %.1f, H %.1f, %s preferred)", pose.status().message(),
                        selection.gric_essential, selection.gric_homography, TwoViewModelName(selection.model)));
    pose.status().ForEachPayload(
        [&](absl::string_view url, const absl::Cord& payload) { status.SetPayload(url, payload); });
    return status;
  }
  pose->gric_essential = selection.gric_essential;
  pose->gric_homography = selection.gric_homography;
  return pose;
}

absl::Status PoseEstimator::Triangulate(std::span<const Eigen::Vector2d> ref, std::span<const Eigen::Vector2d> cur,
                                        TwoViewPose* pose) const {
  const Rigid3d ref_from_ref;
  TriangulationChecks checks;
  checks.min_parallax_deg = 0.0;  // judged on the median below
  checks.max_reprojection_norm = options_.max_reprojection;
  std::vector<double> parallax;
  for (int i : pose->inliers) {
    const auto x = TriangulateChecked(ref_from_ref, pose->cur_from_ref, ref[i], cur[i], checks);
    if (!x) continue;
    pose->point_indices.push_back(i);
    pose->points_ref.push_back(*x);
    parallax.push_back(ParallaxAngleDeg(ref_from_ref, pose->cur_from_ref, *x));
  }
  const int triangulated = static_cast<int>(pose->points_ref.size());
  if (triangulated < options_.min_inliers) {
    return Degenerate("correspondences", absl::StrCat("only ", triangulated, " of ", pose->inliers.size(),
                                                      " inliers triangulate in front of both cameras"));
  }
  // The parallax of the parallax_rank-th best point (the median when there are fewer than twice
  // as many): enough well-triangulated points, however many far ones the scene also holds.
  const size_t rank = std::min(static_cast<size_t>(options_.parallax_rank), parallax.size() / 2);
  const size_t index = parallax.size() - 1 - rank;
  std::nth_element(parallax.begin(), parallax.begin() + index, parallax.end());
  pose->parallax_deg = parallax[index];
  if (pose->parallax_deg < options_.min_parallax_deg) {
    return Degenerate("correspondences",
                      absl::StrFormat("parallax %.2f deg < %.2f deg at the %d-th best of %d triangulated points (pure "
                                      "rotation or too small a baseline)",
                                      pose->parallax_deg, options_.min_parallax_deg, static_cast<int>(rank) + 1,
                                      static_cast<int>(parallax.size())));
  }
  return absl::OkStatus();
}

}  // namespace marrt
