// absl::Status (the core's errors) -> grpc::Status at the service edge. Codes map one to one;
// the message (which names the field) is kept.
#pragma once

#include <grpcpp/support/status.h>

#include "absl/status/status.h"

namespace marrt {

inline grpc::Status ToGrpcStatus(const absl::Status& status) {
  if (status.ok()) return grpc::Status::OK;
  // absl and gRPC share the canonical code numbering.
  return grpc::Status(static_cast<grpc::StatusCode>(status.code()), std::string(status.message()));
}

}  // namespace marrt
