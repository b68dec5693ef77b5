#include "server/service/calibrate_reactor.h"

#include <algorithm>
#include <set>

#include <glog/logging.h>

#include "absl/strings/str_cat.h"
#include "server/core/camera/calibration_io.h"
#include "server/core/util/field_error.h"
#include "server/service/frame_proto.h"
#include "server/service/reaction_guard.h"
#include "server/service/status_mapping.h"

namespace marrt {
namespace {

v1::CameraModel ToProto(const CameraIntrinsics& cam) {
  v1::CameraModel out;
  out.set_width(cam.width);
  out.set_height(cam.height);
  out.set_fx(cam.fx);
  out.set_fy(cam.fy);
  out.set_cx(cam.cx);
  out.set_cy(cam.cy);
  for (double d : cam.distortion) out.add_distortion(d);
  return out;
}

}  // namespace

CalibrateReactor::CalibrateReactor(ServiceContext* context, v1::CalibrateResponse* result)
    : context_(context), result_(result) {
  worker_ = std::thread([this] { Run(); });
  StartRead(&request_);
}

void CalibrateReactor::Configure(const v1::CalibrationConfig& config) {
  BoardCalibratorOptions options;
  switch (config.board()) {
    case v1::BOARD_TYPE_UNSPECIFIED:
    case v1::BOARD_TYPE_CHESSBOARD: options.board.board = BoardType::kChessboard; break;
    case v1::BOARD_TYPE_CHARUCO: options.board.board = BoardType::kCharuco; break;
    default:
      context_->metrics.CountRejection("config.board");
      error_ = grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                            absl::StrCat("config.board: unknown board type ", config.board()));
      return;
  }
  options.board.columns = static_cast<int>(std::min<uint32_t>(config.columns(), 1000));
  options.board.rows = static_cast<int>(std::min<uint32_t>(config.rows(), 1000));
  options.board.square_size_m = config.square_size_m();
  options.board.marker_size_m = config.marker_size_m();
  if (!config.charuco_dictionary().empty()) options.board.charuco_dictionary = config.charuco_dictionary();
  absl::StatusOr<BoardCalibrator> calibrator = BoardCalibrator::Create(options);
  if (!calibrator.ok()) {
    const std::string field = ErrorField(calibrator.status());
    context_->metrics.CountRejection(absl::StrCat("config.", field));
    error_ = grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, absl::StrCat("config.", calibrator.status().message()));
    return;
  }
  calibrator_.emplace(std::move(*calibrator));
  store_as_ = config.store_as();
}

void CalibrateReactor::Reap(std::chrono::steady_clock::time_point now, double timeout_s) {
  if (!mu_.TryLock()) return;
  if (!reads_done_ && !cancelled_ && !pending_ && std::chrono::duration<double>(now - last_read_).count() > timeout_s) {
    context_->metrics.streams_idle_ended++;
    error_ = grpc::Status(grpc::StatusCode::DEADLINE_EXCEEDED, absl::StrCat("the stream sent nothing for ", timeout_s,
                                                                            " s (the server's --idle-timeout-s)"));
    reads_done_ = true;  // the worker finishes the stream with error_
  }
  mu_.Unlock();
}

void CalibrateReactor::OnReadDone(bool ok) {
  absl::MutexLock lock(&mu_);
  last_read_ = std::chrono::steady_clock::now();
  if (!ok) {
    reads_done_ = true;
    return;
  }
  if (!calibrator_) {
    if (request_.kind_case() != v1::CalibrateRequest::kConfig) {
      error_ = grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                            "request.config: the first message of a Calibrate stream must be `config`");
      reads_done_ = true;
      return;
    }
    GuardReaction(
        "request.config", [&] { Configure(request_.config()); }, &error_);
    if (error_) {
      reads_done_ = true;
      return;
    }
    StartRead(&request_);
    return;
  }
  if (request_.kind_case() != v1::CalibrateRequest::kFrame) {
    error_ = grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "request.config: sent twice");
    reads_done_ = true;
    return;
  }
  if (frames_read_ >= kMaxViews) {
    error_ = grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                          absl::StrCat("request.frame: more than ", kMaxViews, " views in one calibration"));
    context_->metrics.CountRejection("request.frame");
    reads_done_ = true;
    return;
  }
  ++frames_read_;
  pending_ = std::move(*request_.mutable_frame());  // the worker reads the next one when done
}

void CalibrateReactor::OnCancel() {
  absl::MutexLock lock(&mu_);
  cancelled_ = true;
}

void CalibrateReactor::Run() {
  for (;;) {
    std::optional<v1::Frame> frame;
    {
      absl::MutexLock lock(&mu_);
      mu_.Await(absl::Condition(
          +[](CalibrateReactor* r) ABSL_EXCLUSIVE_LOCKS_REQUIRED(r->mu_) {
            return r->pending_.has_value() || r->reads_done_ || r->cancelled_;
          },
          this));
      if (cancelled_) {
        Finish(grpc::Status::CANCELLED);
        return;
      }
      if (!pending_) break;  // reads done
      frame = std::exchange(pending_, std::nullopt);
    }
    const uint32_t index = frames_++;
    absl::StatusOr<cv::Mat> gray = absl::UnknownError("not decoded");
    std::optional<grpc::Status> failed;
    GuardReaction(
        "request.frame", [&] { gray = FrameToImage(*frame, context_->options.limits.image, DecodeTarget::kGray); },
        &failed);
    if (failed) gray = absl::InternalError(failed->error_message());
    if (!gray.ok()) {
      context_->metrics.CountRejection(ErrorField(gray.status()));
      v1::RejectedView* rejected = result_->add_rejected();
      rejected->set_index(index);
      rejected->set_reason(std::string(gray.status().message()));
      // Keep the calibrator's view numbering in step with the stream's.
      calibrator_->AddView(cv::Mat());
    } else {
      GuardReaction(
          "request.frame", [&] { calibrator_->AddView(*gray); }, &failed);
      if (failed) {
        absl::MutexLock lock(&mu_);
        if (!error_) error_ = failed;
      }
    }
    absl::MutexLock lock(&mu_);
    if (!reads_done_ && !cancelled_) StartRead(&request_);
  }
  std::optional<grpc::Status> error;
  {
    absl::MutexLock lock(&mu_);
    error = error_;
  }
  if (!error && !calibrator_) {
    error = grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "request.config: the stream ended before its `config`");
  }
  if (!error) {
    grpc::Status result;
    GuardReaction(
        "calibration", [&] { result = Calibrate(); }, &error);
    if (!error) error = result;
  }
  Finish(*error);
}

grpc::Status CalibrateReactor::Calibrate() {
  absl::StatusOr<CalibrationReport> report = calibrator_->Calibrate();
  // Views the calibrator rejected (decode failures are already listed, with their own reason).
  std::set<uint32_t> listed;
  for (const auto& r : result_->rejected()) listed.insert(r.index());
  if (report.ok()) {
    for (const ViewResult& view : report->rejected) {
      if (listed.count(view.index)) continue;
      v1::RejectedView* rejected = result_->add_rejected();
      rejected->set_index(view.index);
      rejected->set_reason(view.reason);
    }
  }
  std::sort(result_->mutable_rejected()->begin(), result_->mutable_rejected()->end(),
            [](const v1::RejectedView& a, const v1::RejectedView& b) { return a.index() < b.index(); });
  if (!report.ok()) return ToGrpcStatus(report.status());
  *result_->mutable_camera() = ToProto(report->intrinsics);
  result_->set_rms_px(report->rms_px);
  for (double e : report->per_view_error_px) result_->add_per_view_error_px(e);
  result_->set_views_used(static_cast<uint32_t>(report->used_views.size()));
  CalibrationQuality quality;
  quality.rms_px = report->rms_px;
  quality.per_view_error_px = report->per_view_error_px;
  absl::StatusOr<std::string> yaml = CalibrationYamlText(report->intrinsics, quality);
  if (yaml.ok()) result_->set_yaml(*yaml);
  if (!store_as_.empty()) context_->calibrations.Put(store_as_, report->intrinsics);
  LOG(INFO) << "calibrated from " << report->used_views.size() << " views, RMS " << report->rms_px << " px"
            << (store_as_.empty() ? "" : absl::StrCat(", stored as '", store_as_, "'"));
  return grpc::Status::OK;
}

void CalibrateReactor::OnDone() {
  if (worker_.joinable()) worker_.join();
  {
    absl::MutexLock lock(&context_->streams_mu);
    --context_->calibrate_streams;
    context_->calibrate_reactors.erase(this);
  }
  delete this;
}

}  // namespace marrt
