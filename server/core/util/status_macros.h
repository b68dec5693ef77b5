// Status propagation helpers over absl::Status / absl::StatusOr. Errors that come from client
// data carry a message naming the offending field; see server/service/status_mapping.h for the
// mapping onto gRPC codes at the service edge.
#pragma once

#include "absl/status/status.h"
#include "absl/status/statusor.h"

#define MARRT_CONCAT_INNER(a, b) a##b
#define MARRT_CONCAT(a, b) MARRT_CONCAT_INNER(a, b)

#define MARRT_RETURN_IF_ERROR(expr)                \
  do {                                             \
    ::absl::Status _marrt_status = (expr);         \
    if (!_marrt_status.ok()) return _marrt_status; \
  } while (0)

// `tmp` is a name and `lhs` a declaration ("const Mesh mesh"): neither can be parenthesised.
// NOLINTBEGIN(bugprone-macro-parentheses)
#define MARRT_ASSIGN_OR_RETURN_IMPL(tmp, lhs, expr) \
  auto tmp = (expr);                                \
  if (!tmp.ok()) return tmp.status();               \
  lhs = std::move(*tmp)
// NOLINTEND(bugprone-macro-parentheses)

#define MARRT_ASSIGN_OR_RETURN(lhs, expr) \
  MARRT_ASSIGN_OR_RETURN_IMPL(MARRT_CONCAT(_marrt_statusor_, __LINE__), lhs, expr)
