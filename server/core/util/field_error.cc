#include "server/core/util/field_error.h"

#include "absl/strings/cord.h"
#include "absl/strings/str_cat.h"

namespace marrt {
namespace {
constexpr char kFieldPayload[] = "type.marrt/field";
}  // namespace

absl::Status FieldError(absl::StatusCode code, absl::string_view field, absl::string_view message) {
  absl::Status status(code, absl::StrCat(field, ": ", message));
  status.SetPayload(kFieldPayload, absl::Cord(field));
  return status;
}

std::string ErrorField(const absl::Status& status) {
  const auto payload = status.GetPayload(kFieldPayload);
  return payload ? std::string(*payload) : std::string();
}

}  // namespace marrt
