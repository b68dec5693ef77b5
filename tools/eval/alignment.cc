#include "tools/eval/alignment.h"

#include <algorithm>
#include <cmath>

#include <Eigen/LU>
#include <Eigen/SVD>

#include "absl/strings/str_cat.h"

namespace marrt::eval {
namespace {

// Relative thresholds on the spread of a centred point set. Points built from exact collinear
// coordinates keep a rounding spread of ~1e-16 of their extent; real or noisy data lie far above.
constexpr double kCoincidentRelTol = 1e-12;
constexpr double kCollinearRelTol = 1e-9;

enum class Shape { kGeneral, kCollinear, kCoincident };

Eigen::Vector3d Mean(const std::vector<Eigen::Vector3d>& points) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const auto& p : points) sum += p;
  return sum / static_cast<double>(points.size());
}

// Classifies a point set by the spread along its principal axes, relative to its extent and its
// distance from the origin. The SVD of the centred n x 3 points resolves a spread of ~1e-16 of
// the extent; the eigenvalues of their 3x3 scatter would only resolve its square root, ~1e-8.
Shape Classify(const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& mean) {
  Eigen::Matrix<double, Eigen::Dynamic, 3> centred(points.size(), 3);
  for (size_t i = 0; i < points.size(); ++i) centred.row(static_cast<Eigen::Index>(i)) = (points[i] - mean).transpose();
  const Eigen::Vector3d sd = Eigen::JacobiSVD<Eigen::Matrix<double, Eigen::Dynamic, 3>>(centred).singularValues() /
                             std::sqrt(static_cast<double>(points.size()));
  if (sd(0) <= kCoincidentRelTol * std::max(1.0, mean.norm())) return Shape::kCoincident;
  if (sd(1) <= kCollinearRelTol * sd(0)) return Shape::kCollinear;
  return Shape::kGeneral;
}

absl::Status CheckFinite(const std::vector<Eigen::Vector3d>& points, const char* name) {
  for (size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite())
      return absl::InvalidArgumentError(absl::StrCat("Umeyama: ", name, "[", i, "] is not finite"));
  }
  return absl::OkStatus();
}

absl::Status CheckShape(Shape shape, const char* name, const UmeyamaOptions& options, bool is_src) {
  switch (shape) {
    case Shape::kGeneral: return absl::OkStatus();
    case Shape::kCollinear:
      if (options.allow_non_unique_rotation) return absl::OkStatus();
      return absl::InvalidArgumentError(
          absl::StrCat("Umeyama: ", name, " points are collinear, so the rotation about their line is not determined"));
    case Shape::kCoincident:
      // Without scale a coincident set still fixes every residual; with scale the source must
      // have spread or the scale is 0/0.
      if (options.allow_non_unique_rotation && !(options.estimate_scale && is_src)) return absl::OkStatus();
      return absl::InvalidArgumentError(absl::StrCat("Umeyama: all ", name, " points coincide"));
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<Sim3d> UmeyamaAlign(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                                   const UmeyamaOptions& options) {
  if (absl::Status st = options.Check(); !st.ok()) return st;
  if (src.size() != dst.size()) {
    return absl::InvalidArgumentError(
        absl::StrCat("Umeyama: src has ", src.size(), " points but dst has ", dst.size()));
  }
  if (src.size() < 3) {
    return absl::InvalidArgumentError(absl::StrCat("Umeyama: needs at least 3 point pairs, got ", src.size()));
  }
  if (absl::Status st = CheckFinite(src, "src"); !st.ok()) return st;
  if (absl::Status st = CheckFinite(dst, "dst"); !st.ok()) return st;

  const Eigen::Vector3d mean_src = Mean(src);
  const Eigen::Vector3d mean_dst = Mean(dst);
  if (absl::Status st = CheckShape(Classify(src, mean_src), "src", options, true); !st.ok()) return st;
  if (absl::Status st = CheckShape(Classify(dst, mean_dst), "dst", options, false); !st.ok()) return st;

  // Umeyama eq. (38)-(42): Sigma = 1/n sum (dst_i - mu_dst)(src_i - mu_src)^T = U D V^T,
  // R = U S V^T with S = diag(1, 1, det(U) det(V)), c = tr(D S) / sigma_src^2, t = mu_dst - c R mu_src.
  const double n = static_cast<double>(src.size());
  Eigen::Matrix3d sigma = Eigen::Matrix3d::Zero();
  double var_src = 0.0;
  for (size_t i = 0; i < src.size(); ++i) {
    const Eigen::Vector3d s = src[i] - mean_src;
    sigma += (dst[i] - mean_dst) * s.transpose();
    var_src += s.squaredNorm();
  }
  sigma /= n;
  var_src /= n;

  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(sigma, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Vector3d s_diag = Eigen::Vector3d::Ones();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0.0) s_diag(2) = -1.0;

  Sim3d dst_from_src;
  dst_from_src.rotation = svd.matrixU() * s_diag.asDiagonal() * svd.matrixV().transpose();
  dst_from_src.scale = options.estimate_scale ? svd.singularValues().dot(s_diag) / var_src : 1.0;
  dst_from_src.translation = mean_dst - dst_from_src.scale * (dst_from_src.rotation * mean_src);
  return dst_from_src;
}

}  // namespace marrt::eval
