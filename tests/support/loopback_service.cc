#include "tests/support/loopback_service.h"

#include <chrono>

namespace marrt::testing {

LoopbackService::LoopbackService(const ServiceOptions& options) : service_(std::make_unique<MarrtService>(options)) {
  grpc::ServerBuilder builder;
  builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port_);
  builder.RegisterService(service_.get());
  server_ = builder.BuildAndStart();
  if (!server_) port_ = 0;
  channel_ = grpc::CreateChannel("127.0.0.1:" + std::to_string(port_), grpc::InsecureChannelCredentials());
}

LoopbackService::~LoopbackService() {
  if (!server_) return;
  service_->BeginShutdown();
  server_->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(5));
}

v1::TrackRequest SmallCameraOpen(const std::string& session_id) {
  v1::TrackRequest r;
  r.mutable_open()->set_session_id(session_id);
  v1::CameraModel* m = r.mutable_open()->mutable_camera();
  m->set_width(64);
  m->set_height(48);
  m->set_fx(60);
  m->set_fy(60);
  m->set_cx(31.5);
  m->set_cy(23.5);
  return r;
}

}  // namespace marrt::testing
