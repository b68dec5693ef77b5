#include "server/core/understand/robust_options.h"

#include <string>

#include "absl/strings/str_cat.h"
#include "server/core/util/field_error.h"

namespace marrt {

absl::Status RobustOptions::Check() const {
  if (absl::Status s = evaluator.Check(); !s.ok()) return PrefixField(s, "evaluator");
  if (min_inliers < 0) return InvalidField("min_inliers", absl::StrCat("must be >= 0, got ", min_inliers));
  if (refine_iterations < 1) {
    return InvalidField("refine_iterations", absl::StrCat("must be >= 1, got ", refine_iterations));
  }
  return absl::OkStatus();
}

}  // namespace marrt
