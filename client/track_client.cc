#include "client/track_client.h"

#include <chrono>
#include <condition_variable>
#include <map>
#include <mutex>
#include <thread>

#include <google/protobuf/util/json_util.h>

#include "absl/strings/str_cat.h"
#include "server/core/util/bounded_file.h"
#include "server/core/util/status_macros.h"
#include "server/core/util/timing.h"

namespace marrt::client {

absl::Status TrackClientOptions::Check() const {
  if (!(fps > 0.0 && fps <= 1000.0)) return absl::InvalidArgumentError("--fps must lie in (0, 1000]");
  if (encoder.jpeg_quality < 1 || encoder.jpeg_quality > 100) {
    return absl::InvalidArgumentError("--jpeg-quality must lie in [1, 100]");
  }
  if (composite_jpeg_quality < 0 || composite_jpeg_quality > 100) {
    return absl::InvalidArgumentError("--composite-quality must lie in [1, 100]");
  }
  return absl::OkStatus();
}

TrackClient::TrackClient(std::shared_ptr<grpc::Channel> channel, TrackClientOptions options)
    : channel_(std::move(channel)), options_(std::move(options)) {}

namespace {

bool IsFrameResponse(const v1::TrackResponse& r) { return !r.has_started() && !r.has_control() && r.state() != 0; }

}  // namespace

v1::SessionOpen SessionOpenFor(const TrackClientOptions& options, const CameraIntrinsics& camera) {
  v1::SessionOpen result;
  v1::SessionOpen* open = &result;
  open->set_session_id(options.session_id);
  open->set_camera_id(options.camera_id);
  v1::CameraModel* model = open->mutable_camera();
  model->set_width(camera.width);
  model->set_height(camera.height);
  model->set_fx(camera.fx);
  model->set_fy(camera.fy);
  model->set_cx(camera.cx);
  model->set_cy(camera.cy);
  for (double d : camera.distortion) model->add_distortion(d);
  open->mutable_outputs()->set_features(options.send_features);
  if (options.scale_reference) *open->mutable_scale_reference() = *options.scale_reference;
  if (options.undistort_frames) open->mutable_options()->mutable_preprocess()->set_undistort_frames(true);
  open->mutable_outputs()->mutable_depth()->set_enabled(options.depth);
  open->mutable_outputs()->mutable_composite()->set_enabled(options.composite);
  open->mutable_outputs()->set_composite_jpeg_quality(static_cast<uint32_t>(options.composite_jpeg_quality));
  for (const v1::VirtualModel& m : options.models) *open->add_models() = m;
  if (options.open_overrides) open->MergeFrom(*options.open_overrides);
  return result;
}

absl::StatusOr<v1::SessionOpen> ReadSessionOpenJson(const std::string& path) {
  MARRT_ASSIGN_OR_RETURN(const std::string text, ReadBoundedFile(path, 16 << 20, "--open"));
  v1::SessionOpen open;
  google::protobuf::util::JsonParseOptions options;
  options.ignore_unknown_fields = false;
  const auto status = google::protobuf::util::JsonStringToMessage(text, &open, options);
  if (!status.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("--open ", path, ": ", status.message().as_string()));
  }
  return open;
}

absl::StatusOr<StreamSummary> TrackClient::Run(FrameSource* source, const CameraIntrinsics& camera,
                                               const std::function<void(const v1::TrackResponse&)>& on_response) {
  if (absl::Status st = options_.Check(); !st.ok()) return st;
  if (absl::Status st = camera.Check(); !st.ok()) return st;
  auto stub = v1::MarrtService::NewStub(channel_);
  grpc::ClientContext context;
  std::unique_ptr<grpc::ClientReaderWriter<v1::TrackRequest, v1::TrackResponse>> stream = stub->Track(&context);

  StreamSummary summary;
  const Stopwatch wall;
  std::mutex mu;
  std::condition_variable answered_cv;
  int answered = 0;        // frame responses received (guarded by mu)
  bool reader_done = false;  // guarded by mu
  std::vector<v1::TrackRequest> controls;  // waiting for the writer (guarded by mu)
  std::map<uint64_t, std::chrono::steady_clock::time_point> sent_at;  // by client_sequence (guarded by mu)
  absl::Status source_status;  // written by the writer thread only, read after join

  std::thread writer([&] {
    v1::TrackRequest open;
    *open.mutable_open() = SessionOpenFor(options_, camera);
    if (!stream->Write(open)) return;
    const auto t0 = std::chrono::steady_clock::now();
    // Waits for frame `sent`'s turn (the previous answer, or its slot at fps); false when the
    // server ended the stream meanwhile.
    auto wait_turn = [&](int sent) {
      if (options_.max_rate) {
        std::unique_lock<std::mutex> lock(mu);
        answered_cv.wait(lock, [&] { return answered >= sent || reader_done; });
        return !reader_done;
      }
      std::this_thread::sleep_until(t0 + std::chrono::duration<double>(sent / options_.fps));
      return true;
    };
    // A live source is read after the wait, so the frame sent is the newest one (latest frame
    // wins); a finite source before it, so decoding or rendering overlaps the wait.
    const bool live = source->live();
    for (int sent = 0;; ++sent) {
      if (live && !wait_turn(sent)) break;
      absl::StatusOr<std::optional<SourceFrame>> next = source->Next();
      if (!next.ok()) {
        source_status = next.status();
        break;
      }
      if (!next->has_value()) break;
      SourceFrame& frame = **next;
      if (!live && !wait_turn(sent)) break;
      std::vector<v1::TrackRequest> pending;
      {
        std::lock_guard<std::mutex> lock(mu);
        pending.swap(controls);
      }
      bool written = true;
      for (const v1::TrackRequest& control : pending) written = written && stream->Write(control);
      if (!written) break;
      v1::TrackRequest request;
      v1::Frame* out = request.mutable_frame();
      out->set_timestamp_s(frame.timestamp_s.value_or(frame.index / options_.fps));
      out->set_client_sequence(static_cast<uint64_t>(frame.index));
      if (absl::Status st = EncodeFrame(frame.image, options_.encoder, out); !st.ok()) {
        source_status = st;
        break;
      }
      {
        std::lock_guard<std::mutex> lock(mu);
        sent_at[out->client_sequence()] = std::chrono::steady_clock::now();
      }
      if (!stream->Write(request)) break;  // the server ended the stream; Finish() says why
      summary.frames_sent = sent + 1;
    }
    stream->WritesDone();
  });

  // The tap: sent once a pose comes with a depth map (or after ten posed frames); a miss is
  // retried ten posed frames later, three times at most.
  int posed = 0, tap_tries = 0, tap_due = 0;
  bool tap_placed = false, tap_in_flight = false;
  v1::TrackResponse response;
  while (stream->Read(&response)) {
    if (response.has_started()) summary.session_id = response.started().session_id();
    if (options_.tap && !tap_placed) {
      if (response.control().has_anchor_placed()) {
        tap_placed = true;
      } else if (tap_in_flight && response.has_error() && response.error().field().rfind("control.place_anchor", 0) == 0) {
        tap_in_flight = false;
        tap_due = posed + 10;
      } else if (!tap_in_flight && tap_tries < 3 && response.has_pose() && ++posed >= tap_due &&
                 (response.has_depth() || posed >= 10 || !options_.depth)) {
        v1::TrackRequest place;
        place.mutable_control()->mutable_place_anchor()->set_anchor_id("tap");
        place.mutable_control()->mutable_place_anchor()->set_u(options_.tap->first);
        place.mutable_control()->mutable_place_anchor()->set_v(options_.tap->second);
        std::lock_guard<std::mutex> lock(mu);
        controls.push_back(std::move(place));
        tap_in_flight = true;
        ++tap_tries;
      }
    }
    if (IsFrameResponse(response)) {
      std::lock_guard<std::mutex> lock(mu);
      ++answered;
      ++summary.frame_responses;
      if (auto it = sent_at.find(response.client_sequence()); it != sent_at.end()) {
        summary.latency_ms.push_back(
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - it->second).count());
        sent_at.erase(it);
      }
    }
    answered_cv.notify_all();
    on_response(response);
  }
  {
    std::lock_guard<std::mutex> lock(mu);
    reader_done = true;
  }
  answered_cv.notify_all();
  writer.join();
  const grpc::Status status = stream->Finish();
  summary.wall_s = wall.ElapsedSeconds();
  if (!source_status.ok()) return source_status;
  if (!status.ok()) {
    return absl::Status(static_cast<absl::StatusCode>(status.error_code()),
                        absl::StrCat("server: ", status.error_message()));
  }
  return summary;
}

}  // namespace marrt::client
