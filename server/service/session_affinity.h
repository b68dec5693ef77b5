// Session affinity (issue 17, proto "Session affinity"): behind a load balancer every camera of
// one session must reach the same server, so clients send the session id as the call metadata
// `x-marrt-session` and the balancer hashes on it. The server holds the header and the open
// message to one id: a header that differs from `open.session_id` would route one session's
// cameras apart, and is refused naming both.
#pragma once

#include <map>
#include <optional>
#include <string>

#include <grpcpp/support/string_ref.h>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace marrt {

inline constexpr char kSessionHeader[] = "x-marrt-session";

// The header's value among a call's metadata; nullopt when the call has none, an error naming the
// header when it is sent twice.
absl::StatusOr<std::optional<std::string>> SessionHeader(
    const std::multimap<grpc::string_ref, grpc::string_ref>& metadata);

// The id the stream opens: `open_session_id`, or the header's value when the open leaves it empty
// (checked like any id). INVALID_ARGUMENT naming `field` when both are set and differ.
absl::StatusOr<std::string> ResolveSessionId(const std::optional<std::string>& header,
                                             absl::string_view open_session_id, absl::string_view field);

// Both in one: `*session_id` (the open's, validated already) becomes the id the stream opens.
absl::Status ApplySessionHeader(const std::multimap<grpc::string_ref, grpc::string_ref>& metadata,
                                absl::string_view field, std::string* session_id);

}  // namespace marrt
