// No exception may escape a gRPC reaction or a session's worker: one that did would end the
// process, or leave a stream unanswered with its session slot held and shutdown blocked. Every
// reaction and worker step that runs code sized or shaped by client input goes through
// RunGuarded, which turns an exception into an INTERNAL status naming where it happened (and
// logs it); the caller answers and finishes as for any other error.
#pragma once

#include <exception>
#include <optional>
#include <string>

#include <glog/logging.h>
#include <grpcpp/support/status.h>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/string_view.h"

namespace marrt {

// The exception's text as sent to a client: bounded, one line.
inline std::string ExceptionSummary(const char* what) {
  std::string text = what == nullptr ? std::string("unknown exception") : std::string(what);
  for (char& c : text) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  if (text.size() > 240) text = text.substr(0, 240) + "...";
  return text;
}

template <typename Body>
absl::Status RunGuarded(absl::string_view where, Body&& body) noexcept {
  try {
    body();
    return absl::OkStatus();
  } catch (const std::exception& e) {
    LOG(ERROR) << where << ": exception: " << e.what();
    return absl::InternalError(absl::StrCat(where, ": internal error: ", ExceptionSummary(e.what())));
  } catch (...) {
    LOG(ERROR) << where << ": unknown exception";
    return absl::InternalError(absl::StrCat(where, ": internal error: unknown exception"));
  }
}

// The same for reactions that end their stream with a grpc::Status: sets `*failed` (if it is
// not already set) when `body` threw.
template <typename Body>
void GuardReaction(absl::string_view where, Body&& body, std::optional<grpc::Status>* failed) noexcept {
  const absl::Status status = RunGuarded(where, std::forward<Body>(body));
  if (!status.ok() && !failed->has_value()) {
    *failed = grpc::Status(grpc::StatusCode::INTERNAL, std::string(status.message()));
  }
}

}  // namespace marrt
