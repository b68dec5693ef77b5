#include "server/service/session_affinity.h"

#include "absl/strings/str_cat.h"
#include "server/core/util/field_error.h"
#include "server/core/util/status_macros.h"
#include "server/service/session_config_proto.h"

namespace marrt {

absl::StatusOr<std::optional<std::string>> SessionHeader(
    const std::multimap<grpc::string_ref, grpc::string_ref>& metadata) {
  auto [first, last] = metadata.equal_range(kSessionHeader);
  if (first == last) return std::nullopt;
  if (std::next(first) != last) {
    return InvalidField(absl::StrCat("metadata ", kSessionHeader), "is sent more than once");
  }
  return std::string(first->second.data(), first->second.size());
}

absl::StatusOr<std::string> ResolveSessionId(const std::optional<std::string>& header,
                                             absl::string_view open_session_id, absl::string_view field) {
  if (!header) return std::string(open_session_id);
  const std::string header_field = absl::StrCat("metadata ", kSessionHeader);
  MARRT_RETURN_IF_ERROR(CheckIdName(header_field, *header));
  if (header->empty()) return std::string(open_session_id);
  if (!open_session_id.empty() && open_session_id != *header) {
    return InvalidField(field, absl::StrCat("'", open_session_id, "' differs from the ", kSessionHeader, " header '",
                                            *header, "' a balancer routes this stream by; send one id in both"));
  }
  return *header;
}

absl::Status ApplySessionHeader(const std::multimap<grpc::string_ref, grpc::string_ref>& metadata,
                                absl::string_view field, std::string* session_id) {
  MARRT_ASSIGN_OR_RETURN(const std::optional<std::string> header, SessionHeader(metadata));
  MARRT_ASSIGN_OR_RETURN(*session_id, ResolveSessionId(header, *session_id, field));
  return absl::OkStatus();
}

}  // namespace marrt
