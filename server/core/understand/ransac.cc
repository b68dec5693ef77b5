#include "server/core/understand/ransac.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "server/core/util/field_error.h"

namespace marrt {

absl::Status RansacOptions::Check() const {
  if (absl::Status s = robust.Check(); !s.ok()) return PrefixField(s, "robust");
  if (max_iterations < 1) return InvalidField("max_iterations", absl::StrCat("must be >= 1, got ", max_iterations));
  if (min_iterations < 0 || min_iterations > max_iterations) {
    return InvalidField("min_iterations",
                        absl::StrCat("must be in [0, max_iterations = ", max_iterations, "], got ", min_iterations));
  }
  if (!(confidence > 0.0 && confidence < 1.0)) {
    return InvalidField("confidence", absl::StrCat("must be in (0, 1), got ", confidence));
  }
  return absl::OkStatus();
}

int RansacRequiredIterations(int num_inliers, int num_observations, int sample_size, double confidence,
                             int max_iterations) {
  if (num_observations <= 0 || num_inliers <= 0) return max_iterations;
  const double w = static_cast<double>(num_inliers) / num_observations;
  const double all_inliers = std::pow(w, sample_size);  // probability a sample holds only inliers
  if (all_inliers >= 1.0) return 0;
  const double denominator = std::log1p(-all_inliers);
  if (!(denominator < 0.0)) return max_iterations;  // w^s below double precision
  const double k = std::ceil(std::log1p(-confidence) / denominator);
  return k >= max_iterations ? max_iterations : static_cast<int>(k);
}

}  // namespace marrt
