#include "client/calibrate_client.h"

#include "absl/strings/str_cat.h"
#include "client/frame_encoder.h"

namespace marrt::client {

absl::StatusOr<v1::CalibrateResponse> CalibrateOverGrpc(std::shared_ptr<grpc::Channel> channel,
                                                        const v1::CalibrationConfig& config, FrameSource* source,
                                                        const std::function<void(int frames_sent)>& on_progress) {
  auto stub = v1::MarrtService::NewStub(channel);
  grpc::ClientContext context;
  v1::CalibrateResponse result;
  std::unique_ptr<grpc::ClientWriter<v1::CalibrateRequest>> writer = stub->Calibrate(&context, &result);
  v1::CalibrateRequest request;
  *request.mutable_config() = config;
  absl::Status source_status;
  if (writer->Write(request)) {
    FrameEncoderOptions png;
    png.encoding = FrameEncoding::kPng;
    for (int sent = 0;;) {
      absl::StatusOr<std::optional<SourceFrame>> next = source->Next();
      if (!next.ok()) {
        source_status = next.status();
        break;
      }
      if (!next->has_value()) break;
      v1::CalibrateRequest frame_request;
      v1::Frame* frame = frame_request.mutable_frame();
      frame->set_timestamp_s((**next).timestamp_s.value_or(sent));
      frame->set_client_sequence(static_cast<uint64_t>((**next).index));
      if (absl::Status st = EncodeFrame((**next).image, png, frame); !st.ok()) {
        source_status = st;
        break;
      }
      if (!writer->Write(frame_request)) break;  // the server ended the stream; Finish() says why
      on_progress(++sent);
    }
  }
  writer->WritesDone();
  const grpc::Status status = writer->Finish();
  if (!source_status.ok()) return source_status;
  if (!status.ok()) {
    return absl::Status(static_cast<absl::StatusCode>(status.error_code()),
                        absl::StrCat("server: ", status.error_message()));
  }
  return result;
}

}  // namespace marrt::client
