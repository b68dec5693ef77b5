// Errors that name the field of client data they are about. The field travels as a payload of
// the absl::Status (so callers need not parse messages) and starts the message, e.g.
// "frame.raw.data: holds 100 bytes but GRAY8 640x480 needs 307200".
#pragma once

#include <string>
#include "absl/strings/string_view.h"

#include "absl/status/status.h"

namespace marrt {

absl::Status FieldError(absl::StatusCode code, absl::string_view field, absl::string_view message);

inline absl::Status InvalidField(absl::string_view field, absl::string_view message) {
  return FieldError(absl::StatusCode::kInvalidArgument, field, message);
}

inline absl::Status UnimplementedField(absl::string_view field, absl::string_view message) {
  return FieldError(absl::StatusCode::kUnimplemented, field, message);
}

// `status` re-rooted under `prefix` for options nested in others: the field "cost" becomes
// "evaluator.cost" and the message follows ("evaluator.cost: must be ..."). A status that names
// no field gets `prefix` as its field. OK stays OK; the code is kept.
absl::Status PrefixField(const absl::Status& status, absl::string_view prefix);

// The field an error is about, or "" when it names none.
std::string ErrorField(const absl::Status& status);

}  // namespace marrt
