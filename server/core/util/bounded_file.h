// Reads a small file whole, refusing one above `max_bytes` before reading past it: for the
// files an operator names on a command line (certificates, keys, token lists). Errors name
// `what` (the flag) and the path.
#pragma once

#include <cstddef>
#include <string>

#include "absl/status/statusor.h"

namespace marrt {

absl::StatusOr<std::string> ReadBoundedFile(const std::string& path, size_t max_bytes, const std::string& what);

}  // namespace marrt
