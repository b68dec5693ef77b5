#include "server/core/understand/estimators/correspondence_check.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <vector>

#include <Eigen/Eigenvalues>

#include "absl/strings/str_cat.h"
#include "server/core/util/field_error.h"

namespace marrt {
namespace {

absl::Status Degenerate(absl::string_view field, absl::string_view message) {
  return FieldError(absl::StatusCode::kFailedPrecondition, field, message);
}

template <int D>
absl::Status CheckFinite(std::span<const Eigen::Matrix<double, D, 1>> points, absl::string_view field) {
  for (size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) return InvalidField(absl::StrCat(field, "[", i, "]"), "non-finite coordinate");
  }
  return absl::OkStatus();
}

// Number of distinct rows of the concatenated coordinates (equal within a relative 1e-12).
template <size_t K>
int CountDistinct(std::vector<std::array<double, K>> rows) {
  std::sort(rows.begin(), rows.end());
  int distinct = rows.empty() ? 0 : 1;
  for (size_t i = 1; i < rows.size(); ++i) {
    for (size_t k = 0; k < K; ++k) {
      if (std::abs(rows[i][k] - rows[i - 1][k]) > 1e-12 * (1.0 + std::abs(rows[i][k]))) {
        ++distinct;
        break;
      }
    }
  }
  return distinct;
}

// Whether the points span fewer than `rank` dimensions (rank 2 in 2D: not all on one line; rank
// 2 in 3D: not all on one line), from the eigenvalues of their scatter matrix.
template <int D>
bool SpansLessThan(std::span<const Eigen::Matrix<double, D, 1>> points, int rank) {
  Eigen::Matrix<double, D, 1> mean = Eigen::Matrix<double, D, 1>::Zero();
  for (const auto& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix<double, D, D> scatter = Eigen::Matrix<double, D, D>::Zero();
  for (const auto& p : points) scatter += (p - mean) * (p - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, D, D>> eig(scatter, Eigen::EigenvaluesOnly);
  const auto& values = eig.eigenvalues();  // ascending
  const double largest = values(D - 1);
  if (!(largest > 0.0)) return true;
  return values(D - rank) <= 1e-12 * largest;
}

absl::Status CheckCount(size_t a, size_t b, int min_count, absl::string_view field, absl::string_view a_name,
                        absl::string_view b_name) {
  if (a != b) {
    return InvalidField(absl::StrCat(field, ".", b_name),
                        absl::StrCat("holds ", b, " points but ", field, ".", a_name, " holds ", a));
  }
  if (static_cast<int>(a) < min_count) {
    return InvalidField(field, absl::StrCat(a, " given, the model needs at least ", min_count));
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status CheckTwoViewCorrespondences(std::span<const Eigen::Vector2d> ref, std::span<const Eigen::Vector2d> cur,
                                         int min_count, absl::string_view field) {
  if (absl::Status s = CheckCount(ref.size(), cur.size(), min_count, field, "ref", "cur"); !s.ok()) return s;
  if (absl::Status s = CheckFinite<2>(ref, absl::StrCat(field, ".ref")); !s.ok()) return s;
  if (absl::Status s = CheckFinite<2>(cur, absl::StrCat(field, ".cur")); !s.ok()) return s;
  std::vector<std::array<double, 4>> rows(ref.size());
  for (size_t i = 0; i < ref.size(); ++i) rows[i] = {ref[i].x(), ref[i].y(), cur[i].x(), cur[i].y()};
  const int distinct = CountDistinct(std::move(rows));
  if (distinct < min_count) {
    return Degenerate(field, absl::StrCat("only ", distinct, " of ", ref.size(),
                                          " correspondences are distinct, the model needs ", min_count));
  }
  if (min_count >= 4) {
    if (SpansLessThan<2>(ref, 2)) return Degenerate(absl::StrCat(field, ".ref"), "all points are collinear");
    if (SpansLessThan<2>(cur, 2)) return Degenerate(absl::StrCat(field, ".cur"), "all points are collinear");
  }
  return absl::OkStatus();
}

absl::Status CheckAbsolutePoseCorrespondences(std::span<const Eigen::Vector3d> points_world,
                                              std::span<const Eigen::Vector2d> xy, int min_count,
                                              absl::string_view field) {
  if (absl::Status s = CheckCount(points_world.size(), xy.size(), min_count, field, "points_world", "xy"); !s.ok()) {
    return s;
  }
  if (absl::Status s = CheckFinite<3>(points_world, absl::StrCat(field, ".points_world")); !s.ok()) return s;
  if (absl::Status s = CheckFinite<2>(xy, absl::StrCat(field, ".xy")); !s.ok()) return s;
  std::vector<std::array<double, 5>> rows(xy.size());
  for (size_t i = 0; i < xy.size(); ++i) {
    rows[i] = {points_world[i].x(), points_world[i].y(), points_world[i].z(), xy[i].x(), xy[i].y()};
  }
  const int distinct = CountDistinct(std::move(rows));
  if (distinct < min_count) {
    return Degenerate(field, absl::StrCat("only ", distinct, " of ", xy.size(),
                                          " correspondences are distinct, the model needs ", min_count));
  }
  if (SpansLessThan<3>(points_world, 2)) {
    return Degenerate(absl::StrCat(field, ".points_world"), "all points are collinear");
  }
  // Collinear observations of non-collinear points: the points lie on a plane through the camera.
  if (SpansLessThan<2>(xy, 2)) return Degenerate(absl::StrCat(field, ".xy"), "all observations are collinear");
  return absl::OkStatus();
}

}  // namespace marrt
