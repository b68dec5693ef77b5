// The Calibrate stream's reactor (CaCal over gRPC): the first request configures the board,
// then every frame is decoded and offered to the BoardCalibrator on the reactor's own worker
// thread — the next frame is read only once the previous one is handled, so a fast client is
// held back by flow control instead of filling memory. When the client half-closes, the
// calibration runs (on the worker) and the result is returned, with every rejected view and
// its reason; with `store_as` the result is also kept for Track sessions.
#pragma once

#include <chrono>
#include <optional>
#include <thread>

#include <grpcpp/grpcpp.h>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "marrt/v1/marrt.grpc.pb.h"
#include "server/core/camera/board_calibrator.h"
#include "server/service/service_context.h"

namespace marrt {

class CalibrateReactor final : public grpc::ServerReadReactor<v1::CalibrateRequest> {
 public:
  CalibrateReactor(ServiceContext* context, v1::CalibrateResponse* result);

  // The service's reaper: a stream that sent nothing for `timeout_s` (while no view is being
  // handled) ends with DEADLINE_EXCEEDED.
  void Reap(std::chrono::steady_clock::time_point now, double timeout_s);

  void OnReadDone(bool ok) override;
  void OnCancel() override;
  void OnDone() override;

 private:
  void Run();
  void Configure(const v1::CalibrationConfig& config) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  grpc::Status Calibrate();

  ServiceContext* const context_;
  v1::CalibrateResponse* const result_;
  v1::CalibrateRequest request_;
  std::optional<BoardCalibrator> calibrator_;  // used by the worker only once configured
  std::string store_as_;
  uint32_t frames_ = 0;
  // Views one calibration may hold (each keeps its corners, or its rejection's reason).
  static constexpr uint32_t kMaxViews = 1000;

  absl::Mutex mu_;
  std::optional<v1::Frame> pending_ ABSL_GUARDED_BY(mu_);
  bool reads_done_ ABSL_GUARDED_BY(mu_) = false;
  std::chrono::steady_clock::time_point last_read_ ABSL_GUARDED_BY(mu_) = std::chrono::steady_clock::now();
  uint32_t frames_read_ ABSL_GUARDED_BY(mu_) = 0;
  bool cancelled_ ABSL_GUARDED_BY(mu_) = false;
  std::optional<grpc::Status> error_ ABSL_GUARDED_BY(mu_);
  std::thread worker_;
};

}  // namespace marrt
