// Bearer tokens for marrt.v1.MarrtService (--auth-tokens FILE): each line of the file is
// `token [principal]` ('#' starts a comment; the principal defaults to "token#<line>"). Every
// rpc but health carries `authorization: Bearer <token>`; a missing, malformed or unknown token
// is UNAUTHENTICATED with a message that says which. Tokens are compared in constant time and
// never logged; the principal is logged with the session. No gRPC types here: the service passes
// the header's value.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace marrt {

class TokenTable {
 public:
  static constexpr size_t kMinTokenLength = 16;
  static constexpr size_t kMaxTokenLength = 4096;
  static constexpr size_t kMaxFileBytes = 1 << 20;

  // Errors name the file and line.
  static absl::StatusOr<TokenTable> Load(const std::string& path);
  static absl::StatusOr<TokenTable> Parse(absl::string_view text, absl::string_view origin);

  // The principal for the value of the `authorization` header (nullopt: no such header).
  absl::StatusOr<std::string> Authenticate(std::optional<absl::string_view> authorization) const;

  size_t size() const { return entries_.size(); }

 private:
  struct Entry {
    std::string token;
    std::string principal;
  };
  std::vector<Entry> entries_;
};

}  // namespace marrt
