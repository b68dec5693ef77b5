// The marrt.v1.Marrt service (gRPC callback API). Track streams get a TrackReactor each,
// Ingest streams an IngestReactor (the server opens the source with GStreamer), Calibrate
// streams a CalibrateReactor. BeginShutdown() ends every open stream cleanly (used on SIGINT/SIGTERM).
#pragma once

#include <memory>

#include "marrt/v1/marrt.grpc.pb.h"
#include "server/service/service_context.h"

namespace marrt {

class MarrtService final : public v1::Marrt::CallbackService {
 public:
  explicit MarrtService(const ServiceOptions& options);

  grpc::ServerBidiReactor<v1::TrackRequest, v1::TrackResponse>* Track(grpc::CallbackServerContext* context) override;
  grpc::ServerWriteReactor<v1::TrackResponse>* Ingest(grpc::CallbackServerContext* context,
                                                      const v1::IngestRequest* request) override;
  grpc::ServerReadReactor<v1::CalibrationRequest>* Calibrate(grpc::CallbackServerContext* context,
                                                             v1::CalibrationResult* result) override;

  // Refuses new streams and ends the open ones after their pending frames are answered.
  void BeginShutdown();

  const ServiceMetrics& metrics() const { return context_.metrics; }
  int active_streams();

 private:
  ServiceContext context_;
};

}  // namespace marrt
