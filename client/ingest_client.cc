#include "client/ingest_client.h"

#include "absl/strings/str_cat.h"
#include "server/service/session_affinity.h"

namespace marrt::client {

absl::Status IngestOverGrpc(std::shared_ptr<grpc::Channel> channel, const v1::IngestRequest& request,
                            const std::function<void(const v1::TrackResponse&)>& on_response) {
  auto stub = v1::MarrtService::NewStub(channel);
  grpc::ClientContext context;
  if (!request.session().session_id().empty()) context.AddMetadata(kSessionHeader, request.session().session_id());
  std::unique_ptr<grpc::ClientReader<v1::TrackResponse>> reader = stub->Ingest(&context, request);
  v1::TrackResponse response;
  while (reader->Read(&response)) on_response(response);
  const grpc::Status status = reader->Finish();
  if (!status.ok()) {
    return absl::Status(static_cast<absl::StatusCode>(status.error_code()),
                        absl::StrCat("server: ", status.error_message()));
  }
  return absl::OkStatus();
}

}  // namespace marrt::client
