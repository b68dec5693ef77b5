#include "server/core/understand/robust_options.h"

#include <string>

#include "absl/strings/str_cat.h"
#include "server/core/util/field_error.h"

namespace marrt {

absl::Status PrefixField(const absl::Status& status, absl::string_view prefix) {
  if (status.ok()) return status;
  const std::string field = ErrorField(status);
  absl::string_view message = status.message();
  if (!field.empty() && message.substr(0, field.size() + 2) == field + ": ") message.remove_prefix(field.size() + 2);
  return FieldError(status.code(), absl::StrCat(prefix, field), message);
}

absl::Status RobustOptions::Check() const {
  if (absl::Status s = evaluator.Check(); !s.ok()) return PrefixField(s, "evaluator.");
  if (min_inliers < 0) return InvalidField("min_inliers", absl::StrCat("must be >= 0, got ", min_inliers));
  return absl::OkStatus();
}

}  // namespace marrt
