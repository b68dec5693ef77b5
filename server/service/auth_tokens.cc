#include "server/service/auth_tokens.h"

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "server/core/util/bounded_file.h"
#include "server/core/util/status_macros.h"

namespace marrt {
namespace {

// Constant time in the length of `b` (the secret), whatever `a` holds.
bool SameSecret(absl::string_view a, absl::string_view b) {
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (size_t i = 0; i < b.size(); ++i) {
    const unsigned char x = i < a.size() ? static_cast<unsigned char>(a[i]) : 0;
    diff |= static_cast<unsigned char>(x ^ static_cast<unsigned char>(b[i]));
  }
  return diff == 0;
}

}  // namespace

absl::StatusOr<TokenTable> TokenTable::Load(const std::string& path) {
  MARRT_ASSIGN_OR_RETURN(const std::string text, ReadBoundedFile(path, kMaxFileBytes, "--auth-tokens"));
  return Parse(text, path);
}

absl::StatusOr<TokenTable> TokenTable::Parse(absl::string_view text, absl::string_view origin) {
  TokenTable table;
  int line_number = 0;
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    ++line_number;
    if (const size_t hash = line.find('#'); hash != absl::string_view::npos) line = line.substr(0, hash);
    line = absl::StripAsciiWhitespace(line);
    if (line.empty()) continue;
    const std::vector<absl::string_view> words = absl::StrSplit(line, absl::ByAnyChar(" \t\r"), absl::SkipEmpty());
    const std::string where = absl::StrCat(origin, ":", line_number);
    if (words.size() > 2) return absl::InvalidArgumentError(absl::StrCat(where, ": expected `token [principal]`"));
    const absl::string_view token = words[0];
    if (token.size() < kMinTokenLength || token.size() > kMaxTokenLength) {
      return absl::InvalidArgumentError(absl::StrCat(where, ": a token must have ", kMinTokenLength, " to ",
                                                     kMaxTokenLength, " characters, this one has ", token.size()));
    }
    for (const Entry& e : table.entries_) {
      if (e.token == token) return absl::InvalidArgumentError(absl::StrCat(where, ": the token is listed twice"));
    }
    table.entries_.push_back(
        {std::string(token), words.size() == 2 ? std::string(words[1]) : absl::StrCat("token#", line_number)});
  }
  if (table.entries_.empty()) return absl::InvalidArgumentError(absl::StrCat(origin, ": lists no token"));
  return table;
}

absl::StatusOr<std::string> TokenTable::Authenticate(std::optional<absl::string_view> authorization) const {
  if (!authorization) {
    return absl::UnauthenticatedError("no `authorization: Bearer <token>` metadata: this server requires a token");
  }
  absl::string_view value = absl::StripAsciiWhitespace(*authorization);
  if (value.size() < 7 || !absl::EqualsIgnoreCase(value.substr(0, 7), "bearer ")) {
    return absl::UnauthenticatedError("the `authorization` metadata is not `Bearer <token>`");
  }
  value = absl::StripAsciiWhitespace(value.substr(7));
  const Entry* match = nullptr;
  for (const Entry& e : entries_) {
    if (SameSecret(value, e.token) && match == nullptr) match = &e;
  }
  if (match == nullptr) return absl::UnauthenticatedError("the bearer token is not valid on this server");
  return match->principal;
}

}  // namespace marrt
