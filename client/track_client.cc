#include "client/track_client.h"

#include <chrono>
#include <condition_variable>
#include <map>
#include <mutex>
#include <optional>
#include <random>
#include <thread>
#include <vector>

#include <google/protobuf/util/json_util.h>

#include "absl/strings/str_cat.h"
#include "server/core/util/bounded_file.h"
#include "server/core/util/status_macros.h"
#include "server/core/util/timing.h"
#include "server/service/session_affinity.h"

namespace marrt::client {

absl::Status TrackClientOptions::Check() const {
  if (!(fps > 0.0 && fps <= 1000.0)) return absl::InvalidArgumentError("--fps must lie in (0, 1000]");
  if (encoder.jpeg_quality < 1 || encoder.jpeg_quality > 100) {
    return absl::InvalidArgumentError("--jpeg-quality must lie in [1, 100]");
  }
  if (composite_jpeg_quality < 0 || composite_jpeg_quality > 100) {
    return absl::InvalidArgumentError("--composite-quality must lie in [1, 100]");
  }
  if (map_every < 0 || map_every > (1 << 20)) return absl::InvalidArgumentError("--map-every must lie in [0, 1048576]");
  if (reconnect_attempts < 0 || reconnect_attempts > 1000) {
    return absl::InvalidArgumentError("--reconnect must lie in [0, 1000]");
  }
  if (!(reconnect_backoff_s >= 0.0 && reconnect_backoff_s <= 60.0)) {
    return absl::InvalidArgumentError("reconnect_backoff_s must lie in [0, 60]");
  }
  return absl::OkStatus();
}

TrackClient::TrackClient(std::shared_ptr<grpc::Channel> channel, TrackClientOptions options, ChannelFactory reconnect)
    : channel_(std::move(channel)), options_(std::move(options)), reconnect_(std::move(reconnect)) {}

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
  model->set_readout_s(camera.readout_s);
  open->mutable_outputs()->set_features(options.send_features);
  if (options.scale_reference) *open->mutable_scale_reference() = *options.scale_reference;
  if (options.undistort_frames) open->mutable_options()->mutable_preprocess()->set_undistort_frames(true);
  open->mutable_outputs()->mutable_depth()->set_enabled(options.depth);
  open->mutable_outputs()->mutable_composite()->set_enabled(options.composite);
  if (options.map_every > 0) {
    open->mutable_outputs()->mutable_map()->set_enabled(true);
    open->mutable_outputs()->mutable_map()->set_every_n_frames(static_cast<uint32_t>(options.map_every));
  }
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

namespace {

using TrackStream = grpc::ClientReaderWriter<v1::TrackRequest, v1::TrackResponse>;

bool IsFrameResponse(const v1::TrackResponse& r) { return !r.has_started() && !r.has_control() && r.state() != 0; }

// What the writer thread and the reading caller share during one stream.
struct StreamState {
  std::mutex mu;
  std::condition_variable answered_cv;
  int answered = 0;                        // frame responses received (guarded by mu)
  bool started = false;                    // the session started (guarded by mu)
  bool reader_done = false;                // guarded by mu
  bool stop_writing = false;               // a drain notice came and the client moves (guarded by mu)
  std::vector<v1::TrackRequest> controls;  // waiting for the writer (guarded by mu)
  std::map<uint64_t, std::chrono::steady_clock::time_point> sent_at;  // by client_sequence (guarded by mu)
};

// Whether the writer should send no more frames on this stream.
bool WriterStops(StreamState* state) {
  std::lock_guard<std::mutex> lock(state->mu);
  return state->reader_done || state->stop_writing;
}

// Waits for frame `sent`'s turn (the previous answer with max_rate, else its slot at fps after
// `t0`); false when the server ended the stream or the client moves meanwhile.
bool WaitTurn(const TrackClientOptions& options, std::chrono::steady_clock::time_point t0, int sent,
              StreamState* state) {
  if (options.max_rate) {
    std::unique_lock<std::mutex> lock(state->mu);
    state->answered_cv.wait(lock, [&] { return state->answered >= sent || state->reader_done || state->stop_writing; });
    return !state->reader_done && !state->stop_writing;
  }
  std::this_thread::sleep_until(t0 + std::chrono::duration<double>(sent / options.fps));
  return !WriterStops(state);
}

// Waits for the answer to the open message: true once the session started, false when the
// stream ended instead (a refused open consumes no frame of the source).
bool WaitStarted(StreamState* state) {
  std::unique_lock<std::mutex> lock(state->mu);
  state->answered_cv.wait(lock, [&] { return state->started || state->reader_done; });
  return state->started;
}

// Writes the controls queued by the reader; false when a write fails.
bool WriteControls(TrackStream* stream, StreamState* state) {
  std::vector<v1::TrackRequest> pending;
  {
    std::lock_guard<std::mutex> lock(state->mu);
    pending.swap(state->controls);
  }
  bool written = true;
  for (const v1::TrackRequest& control : pending) written = written && stream->Write(control);
  return written;
}

// The request carrying `frame`, encoded as `options` say (or as it came, already encoded).
absl::StatusOr<v1::TrackRequest> FrameRequest(const SourceFrame& frame, const TrackClientOptions& options) {
  v1::TrackRequest request;
  v1::Frame* out = request.mutable_frame();
  if (frame.encoded != nullptr) {
    *out = *frame.encoded;
  } else {
    MARRT_RETURN_IF_ERROR(EncodeFrame(frame.image, options.encoder, out));
  }
  out->set_timestamp_s(frame.timestamp_s.value_or(frame.index / options.fps));
  out->set_client_sequence(static_cast<uint64_t>(frame.index));
  return request;
}

// The writer thread: the open message, then (once the session started) the source's frames, each
// in its turn and after the controls queued before it, until the source ends (`*source_ended`)
// or fails (`*source_status`), the server ends the stream, or the client moves after a drain.
// `*frames_sent` counts the frames written.
void WriteStream(const TrackClientOptions& options, const v1::SessionOpen& session_open, FrameSource* source,
                 TrackStream* stream, StreamState* state, int* frames_sent, bool* source_ended,
                 absl::Status* source_status) {
  v1::TrackRequest open;
  *open.mutable_open() = session_open;
  if (!stream->Write(open) || !WaitStarted(state)) {
    stream->WritesDone();
    return;
  }
  const auto t0 = std::chrono::steady_clock::now();
  // A live source is read after the wait, so the frame sent is the newest one (latest frame
  // wins); a finite source before it, so decoding or rendering overlaps the wait.
  const bool live = source->live();
  for (int sent = 0;; ++sent) {
    if (live && !WaitTurn(options, t0, sent, state)) break;
    if (!live && WriterStops(state)) break;
    absl::StatusOr<std::optional<SourceFrame>> next = source->Next();
    if (!next.ok()) {
      *source_status = next.status();
      break;
    }
    if (!next->has_value()) {
      *source_ended = true;
      break;
    }
    const SourceFrame& frame = **next;
    if (!live) WaitTurn(options, t0, sent, state);  // the frame read goes out even if the client moves now
    if (!WriteControls(stream, state)) break;
    absl::StatusOr<v1::TrackRequest> request = FrameRequest(frame, options);
    if (!request.ok()) {
      *source_status = request.status();
      break;
    }
    {
      std::lock_guard<std::mutex> lock(state->mu);
      state->sent_at[request->frame().client_sequence()] = std::chrono::steady_clock::now();
    }
    if (!stream->Write(*request)) break;  // the server ended the stream; Finish() says why
    ++*frames_sent;
  }
  stream->WritesDone();
}

// The tap: sent once a pose comes with a depth map (or after ten posed frames); a miss is
// retried ten posed frames later, three times at most.
class TapPlacer {
 public:
  explicit TapPlacer(const TrackClientOptions& options) : options_(options) {}

  // The place_anchor control to send after `response`, when one is due.
  std::optional<v1::TrackRequest> OnResponse(const v1::TrackResponse& response) {
    if (!options_.tap || placed_) return std::nullopt;
    if (response.control().has_anchor_placed()) {
      placed_ = true;
    } else if (in_flight_ && response.has_error() && response.error().field().rfind("control.place_anchor", 0) == 0) {
      in_flight_ = false;
      due_ = posed_ + 10;
    } else if (!in_flight_ && tries_ < 3 && response.has_pose() && ++posed_ >= due_ &&
               (response.has_depth() || posed_ >= 10 || !options_.depth)) {
      v1::TrackRequest place;
      place.mutable_control()->mutable_place_anchor()->set_anchor_id("tap");
      place.mutable_control()->mutable_place_anchor()->set_u(options_.tap->first);
      place.mutable_control()->mutable_place_anchor()->set_v(options_.tap->second);
      in_flight_ = true;
      ++tries_;
      return place;
    }
    return std::nullopt;
  }

 private:
  const TrackClientOptions& options_;
  int posed_ = 0, tries_ = 0, due_ = 0;
  bool placed_ = false, in_flight_ = false;
};

// A frame's answer: counted, and its latency taken from the time its frame was written.
void CountAnswer(const v1::TrackResponse& response, StreamState* state, StreamSummary* summary) {
  std::lock_guard<std::mutex> lock(state->mu);
  ++state->answered;
  ++summary->frame_responses;
  if (auto it = state->sent_at.find(response.client_sequence()); it != state->sent_at.end()) {
    summary->latencies.push_back(
        {it->first, std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - it->second).count()});
    state->sent_at.erase(it);
  }
}

// What one stream (one session) ended with.
struct StreamEnd {
  grpc::Status status;
  bool started = false;
  bool source_ended = false;
  absl::Status source_status;
  std::optional<v1::DrainNotice> drain;
  std::string server_id;
};

// The caller's side: reads every response until the stream ends (noting the session, queueing
// the tap, counting answers, stopping the writer on a drain notice when the client will move)
// and hands each to `on_response`; then wakes a writer still waiting for an answer.
void ReadStream(const TrackClientOptions& options, bool will_move, TrackStream* stream,
                const std::function<void(const v1::TrackResponse&)>& on_response, StreamState* state,
                StreamSummary* summary, StreamEnd* end) {
  TapPlacer tap(options);
  v1::TrackResponse response;
  while (stream->Read(&response)) {
    if (response.has_started()) {
      summary->session_id = response.started().session_id();
      end->server_id = response.started().server_id();
      std::lock_guard<std::mutex> lock(state->mu);
      state->started = true;
    }
    if (response.has_draining()) {
      end->drain = response.draining();
      std::lock_guard<std::mutex> lock(state->mu);
      state->stop_writing = will_move;
    }
    if (std::optional<v1::TrackRequest> place = tap.OnResponse(response)) {
      std::lock_guard<std::mutex> lock(state->mu);
      state->controls.push_back(*std::move(place));
    }
    if (IsFrameResponse(response)) CountAnswer(response, state, summary);
    state->answered_cv.notify_all();
    on_response(response);
  }
  {
    std::lock_guard<std::mutex> lock(state->mu);
    state->reader_done = true;
  }
  state->answered_cv.notify_all();
}

// One stream on `channel` for session `session_id`, until it ends.
StreamEnd RunStream(const TrackClientOptions& options, bool will_move, const std::shared_ptr<grpc::Channel>& channel,
                    const std::string& session_id, FrameSource* source, const CameraIntrinsics& camera,
                    const std::function<void(const v1::TrackResponse&)>& on_response, StreamSummary* summary) {
  TrackClientOptions stream_options = options;
  stream_options.session_id = session_id;
  const v1::SessionOpen open = SessionOpenFor(stream_options, camera);
  auto stub = v1::MarrtService::NewStub(channel);
  grpc::ClientContext context;
  context.AddMetadata(kSessionHeader, open.session_id());
  std::unique_ptr<TrackStream> stream = stub->Track(&context);
  StreamState state;
  StreamEnd end;
  std::thread writer([&] {
    WriteStream(options, open, source, stream.get(), &state, &summary->frames_sent, &end.source_ended,
                &end.source_status);
  });
  ReadStream(options, will_move, stream.get(), on_response, &state, summary, &end);
  writer.join();
  end.status = stream->Finish();
  end.started = state.started;
  return end;
}

}  // namespace

std::string RandomSessionId() {
  std::random_device device;
  std::mt19937_64 generator((static_cast<uint64_t>(device()) << 32) ^ device() ^
                            static_cast<uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count()));
  return absl::StrCat("c", absl::Hex(generator(), absl::kZeroPad16));
}

absl::StatusOr<StreamSummary> TrackClient::Run(FrameSource* source, const CameraIntrinsics& camera,
                                               const std::function<void(const v1::TrackResponse&)>& on_response,
                                               const std::function<void(const std::string&)>& on_event) {
  if (absl::Status st = options_.Check(); !st.ok()) return st;
  if (absl::Status st = camera.Check(); !st.ok()) return st;
  const auto tell = [&](const std::string& line) {
    if (on_event) on_event(line);
  };
  const bool may_move = reconnect_ != nullptr && options_.reconnect_attempts > 0;
  StreamSummary summary;
  const Stopwatch wall;
  std::shared_ptr<grpc::Channel> channel = channel_;
  std::string session_id = options_.session_id.empty() ? RandomSessionId() : options_.session_id;
  int failures = 0;  // attempts in a row that got no session
  double backoff_s = options_.reconnect_backoff_s;
  std::string connect_error;  // why the last reconnect found no channel
  for (;;) {
    StreamEnd end;
    if (channel != nullptr) {
      end = RunStream(options_, may_move, channel, session_id, source, camera, on_response, &summary);
      if (!end.source_status.ok()) return end.source_status;
      if (end.started) {
        failures = 0;
        backoff_s = options_.reconnect_backoff_s;
      }
      const bool moves = may_move && !end.source_ended &&
                         (end.drain.has_value() || end.status.error_code() == grpc::StatusCode::UNAVAILABLE);
      if (!moves) {
        summary.wall_s = wall.ElapsedSeconds();
        if (!end.status.ok()) {
          return absl::Status(static_cast<absl::StatusCode>(end.status.error_code()),
                              absl::StrCat("server: ", end.status.error_message()));
        }
        return summary;
      }
      if (end.drain) {
        tell(absl::StrCat("server ", end.server_id, " drains (", end.drain->reason(), "): session ", session_id,
                          " ended after ", summary.frame_responses, " answers; reconnecting"));
      } else if (end.started) {
        tell(absl::StrCat("stream cut (", end.status.error_message(), "); reconnecting"));
      }
    }
    if (!end.started) {
      const std::string why = channel == nullptr ? connect_error : end.status.error_message();
      if (++failures >= options_.reconnect_attempts) {
        return absl::UnavailableError(absl::StrCat("server: gave up after ", options_.reconnect_attempts,
                                                   " reconnect attempts; the last: ", why));
      }
      tell(absl::StrCat("attempt ", failures, " of ", options_.reconnect_attempts, " failed (", why, "); again in ",
                        backoff_s, " s"));
      std::this_thread::sleep_for(std::chrono::duration<double>(backoff_s));
      backoff_s = std::min(2.0 * backoff_s, 4.0);
    }
    absl::StatusOr<std::shared_ptr<grpc::Channel>> next = reconnect_();
    if (next.ok()) {
      channel = *std::move(next);
    } else {
      channel = nullptr;
      connect_error = std::string(next.status().message());
    }
    if (options_.session_id.empty()) session_id = RandomSessionId();
  }
}

}  // namespace marrt::client
