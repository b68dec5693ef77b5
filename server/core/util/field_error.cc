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

absl::Status PrefixField(const absl::Status& status, absl::string_view prefix) {
  if (status.ok()) return status;
  const std::string field = ErrorField(status);
  std::string message(status.message());
  if (field.empty()) return FieldError(status.code(), prefix, message);
  const std::string head = field + ": ";
  if (message.rfind(head, 0) == 0) message = message.substr(head.size());
  return FieldError(status.code(), absl::StrCat(prefix, ".", field), message);
}

std::string ErrorField(const absl::Status& status) {
  const auto payload = status.GetPayload(kFieldPayload);
  return payload ? std::string(*payload) : std::string();
}

}  // namespace marrt
