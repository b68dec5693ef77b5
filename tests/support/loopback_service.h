// The service tests' server: marrt's MarrtService in this process, on a free loopback port
// (real gRPC, no mock), and the smallest open message a stream can start with.
#pragma once

#include <memory>
#include <string>

#include <grpcpp/grpcpp.h>

#include "marrt/v1/marrt.grpc.pb.h"
#include "server/service/marrt_service.h"

namespace marrt::testing {

class LoopbackService {
 public:
  // Starts the service with `options` on 127.0.0.1:0; ok() says whether it listens.
  explicit LoopbackService(const ServiceOptions& options);
  // Ends the streams still open and stops the server (within 5 s).
  ~LoopbackService();

  bool ok() const { return port_ != 0; }
  MarrtService& service() { return *service_; }
  const std::shared_ptr<grpc::Channel>& channel() const { return channel_; }
  std::unique_ptr<v1::MarrtService::Stub> NewStub() const { return v1::MarrtService::NewStub(channel_); }

 private:
  std::unique_ptr<MarrtService> service_;
  std::unique_ptr<grpc::Server> server_;
  std::shared_ptr<grpc::Channel> channel_;
  int port_ = 0;
};

// A Track open message for a 64 × 48 pinhole camera (fx = fy = 60, centred), in `session_id`.
v1::TrackRequest SmallCameraOpen(const std::string& session_id = "");

}  // namespace marrt::testing
