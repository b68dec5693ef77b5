#include "media/gst_source.h"

#include <gio/gio.h>
#include <cstring>

#include <glog/logging.h>
#include <gst/app/gstappsink.h>
#include <gst/gst.h>
#include <gst/video/video.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>
#include <utility>

#include "absl/base/thread_annotations.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "media/gst_runtime.h"
#include "server/core/util/field_error.h"
#include "server/core/util/status_macros.h"

namespace marrt {

absl::Status SourceOptions::Check() const {
  if (limits.max_width <= 0) return InvalidField("limits.max_width", "must be positive");
  if (limits.max_height <= 0) return InvalidField("limits.max_height", "must be positive");
  if (!(first_frame_timeout_s > 0.0 && first_frame_timeout_s <= 3600.0)) {
    return InvalidField("first_frame_timeout_s", "must lie in (0, 3600]");
  }
  if (!(reconnect_backoff_initial_s > 0.0 && reconnect_backoff_initial_s <= 3600.0)) {
    return InvalidField("reconnect_backoff_initial_s", "must lie in (0, 3600]");
  }
  if (!(reconnect_backoff_max_s >= reconnect_backoff_initial_s && reconnect_backoff_max_s <= 3600.0)) {
    return InvalidField("reconnect_backoff_max_s", "must lie in [reconnect_backoff_initial_s, 3600]");
  }
  if (max_consecutive_reconnects < 0) return InvalidField("max_consecutive_reconnects", "must not be negative");
  if (!(live_stall_timeout_s > 0.0 && live_stall_timeout_s <= 3600.0)) {
    return InvalidField("live_stall_timeout_s", "must lie in (0, 3600]");
  }
  if (rtsp_latency_ms < 0 || rtsp_latency_ms > 10000) return InvalidField("rtsp_latency_ms", "must lie in [0, 10000]");
  return absl::OkStatus();
}

namespace {

using Clock = std::chrono::steady_clock;

Clock::duration Seconds(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}
double ToSeconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

absl::Status WithUri(const std::string& uri, const absl::Status& cause) {
  return absl::Status(cause.code(), absl::StrCat("source '", uri, "': ", cause.message()));
}

// GStreamer's error domain and code → the status code of its origin: a missing resource, one
// that will not open (often transient), data that cannot be decoded, or GStreamer itself.
absl::StatusCode CodeOf(const GError* error) {
  if (error->domain == GST_RESOURCE_ERROR) {
    return error->code == GST_RESOURCE_ERROR_NOT_FOUND ? absl::StatusCode::kNotFound : absl::StatusCode::kUnavailable;
  }
  if (error->domain == GST_STREAM_ERROR) return absl::StatusCode::kInvalidArgument;
  return absl::StatusCode::kInternal;
}

// An ERROR message as a status (without the URI): "<element>: <message> (<debug>)".
absl::Status StatusOfErrorMessage(GstMessage* message) {
  GError* error = nullptr;
  gchar* debug = nullptr;
  gst_message_parse_error(message, &error, &debug);
  const char* element = GST_MESSAGE_SRC_NAME(message);
  // The debug text names the element path and the cause ("Failed to connect."); one line.
  std::string detail = debug != nullptr ? absl::StrCat(" (", debug, ")") : "";
  std::replace(detail.begin(), detail.end(), '\n', ' ');
  absl::Status status(CodeOf(error),
                      absl::StrCat(element != nullptr ? element : "pipeline", ": ", error->message, detail));
  g_error_free(error);
  g_free(debug);
  return status;
}

// Whether an ERROR message is GStreamer's generic "Internal data stream error" (a source whose
// create() failed without posting its own error).
bool IsGenericFlowError(GstMessage* message) {
  GError* error = nullptr;
  gst_message_parse_error(message, &error, nullptr);
  const bool generic = error->domain == GST_STREAM_ERROR && error->code == GST_STREAM_ERROR_FAILED;
  g_error_free(error);
  return generic;
}

// souphttpsrc (GStreamer 1.22 with libsoup 3) reports a request that never got a response — a
// refused connection, an unknown host — only as the generic stream error; the transport error
// stays in its debug log. Connecting once more with GIO (what libsoup connects with; TCP only,
// bounded) names the cause. When that connection works, the original error stands.
absl::Status ExplainHttpFailure(const SourceUri& uri, const absl::Status& generic) {
  GSocketClient* client = g_socket_client_new();
  g_socket_client_set_timeout(client, 5);
  const guint16 default_port = absl::StartsWith(uri.location, "https://") ? 443 : 80;
  GError* error = nullptr;
  GSocketConnection* connection =
      g_socket_client_connect_to_uri(client, uri.location.c_str(), default_port, nullptr, &error);
  absl::Status explained = generic;
  if (connection == nullptr && error != nullptr) {
    explained = absl::UnavailableError(absl::StrCat("the HTTP server cannot be reached: ", error->message,
                                                    " (GStreamer says: ", generic.message(), ")"));
  }
  if (error != nullptr) g_error_free(error);
  if (connection != nullptr) g_object_unref(connection);
  g_object_unref(client);
  return explained;
}

// Frames larger than the limits are refused on their caps, before videoconvert touches a pixel.
// Runs on a GStreamer streaming thread; the caller reads the verdict.
class SizeGuard {
 public:
  explicit SizeGuard(ImageLimits limits) : limits_(limits) {}

  absl::Status error() const {
    absl::MutexLock lock(&mu_);
    return error_;
  }

  static GstPadProbeReturn Probe(GstPad* /*pad*/, GstPadProbeInfo* info, gpointer data) {
    auto* self = static_cast<SizeGuard*>(data);
    if ((GST_PAD_PROBE_INFO_TYPE(info) & GST_PAD_PROBE_TYPE_BUFFER) != 0) {
      return self->error().ok() ? GST_PAD_PROBE_OK : GST_PAD_PROBE_DROP;
    }
    GstEvent* event = GST_PAD_PROBE_INFO_EVENT(info);
    if (event == nullptr || GST_EVENT_TYPE(event) != GST_EVENT_CAPS) return GST_PAD_PROBE_OK;
    GstCaps* caps = nullptr;
    gst_event_parse_caps(event, &caps);
    const GstStructure* s = caps != nullptr && gst_caps_get_size(caps) > 0 ? gst_caps_get_structure(caps, 0) : nullptr;
    int width = 0, height = 0;
    if (s == nullptr || !gst_structure_get_int(s, "width", &width) || !gst_structure_get_int(s, "height", &height)) {
      return GST_PAD_PROBE_OK;
    }
    if (width <= self->limits_.max_width && height <= self->limits_.max_height) return GST_PAD_PROBE_OK;
    absl::MutexLock lock(&self->mu_);
    if (self->error_.ok()) {
      self->error_ = absl::InvalidArgumentError(absl::StrCat("frame size ", width, "x", height, " exceeds the maximum ",
                                                             self->limits_.max_width, "x", self->limits_.max_height));
    }
    return GST_PAD_PROBE_DROP;
  }

 private:
  const ImageLimits limits_;
  mutable absl::Mutex mu_;
  absl::Status error_ ABSL_GUARDED_BY(mu_);
};

// One built pipeline; stopping (to NULL) and releasing it is the destructor's job.
struct Pipeline {
  GstElement* pipeline = nullptr;
  GstAppSink* sink = nullptr;
  GstBus* bus = nullptr;

  Pipeline() = default;
  Pipeline(const Pipeline&) = delete;
  Pipeline& operator=(const Pipeline&) = delete;
  ~Pipeline() {
    if (pipeline != nullptr) gst_element_set_state(pipeline, GST_STATE_NULL);
    if (bus != nullptr) gst_object_unref(bus);
    if (sink != nullptr) gst_object_unref(sink);
    if (pipeline != nullptr) gst_object_unref(pipeline);
  }
};

const char* FormatOf(DecodeTarget target) { return target == DecodeTarget::kGray ? "GRAY8" : "BGR"; }

// The common end of every pipeline. Queue and appsink are tuned for liveness once it is known.
std::string Tail(DecodeTarget target) {
  return absl::StrCat(
      "queue name=ingest_queue ! videoconvert name=convert ! capsfilter name=ingest_caps caps=video/x-raw,format=",
      FormatOf(target), " ! appsink name=sink sync=false");
}

// The elements of Tail(), by name: the server's own, exempt from a gst: pipeline's allow-list
// (a caller's element cannot take these names: a bin refuses a second element of one name).
bool IsTailElement(GstElement* element) {
  const gchar* name = GST_OBJECT_NAME(element);
  for (const char* own : {"ingest_queue", "convert", "ingest_caps", "sink"}) {
    if (name != nullptr && std::strcmp(name, own) == 0) return true;
  }
  return false;
}

bool HasSourceAncestor(GstElement* element) {
  for (GstObject* parent = GST_OBJECT_PARENT(element); parent != nullptr && GST_IS_ELEMENT(parent);
       parent = GST_OBJECT_PARENT(parent)) {
    GstElementFactory* factory = gst_element_get_factory(GST_ELEMENT(parent));
    const gchar* klass =
        factory != nullptr ? gst_element_factory_get_metadata(factory, GST_ELEMENT_METADATA_KLASS) : nullptr;
    if (klass != nullptr && std::strstr(klass, "Source") != nullptr) return true;
  }
  return false;
}

// Elements a gst: pipeline adds while it runs (decodebin's decoders, a source's plumbing) are
// not on the built pipeline the allow-list was checked on: a sink among them (but an appsink, or
// the internal plumbing of an allowed source element) is locked in the NULL state, so it never
// opens a file or a socket, and the pipeline is failed.
void RefuseDynamicSinks(GstBin* bin, GstBin* /*sub_bin*/, GstElement* element, gpointer /*data*/) {
  GstElementFactory* factory = gst_element_get_factory(element);
  const gchar* klass =
      factory != nullptr ? gst_element_factory_get_metadata(factory, GST_ELEMENT_METADATA_KLASS) : nullptr;
  const bool sink = klass != nullptr && std::strstr(klass, "Sink") != nullptr;
  if (!sink || GST_IS_APP_SINK(element) || HasSourceAncestor(element)) return;
  gst_element_set_locked_state(element, TRUE);
  const std::string text =
      absl::StrCat("the element '", GST_OBJECT_NAME(factory),
                   "' (added while the pipeline ran) is not allowed in gst: pipelines on this server");
  GError* error = g_error_new_literal(GST_CORE_ERROR, GST_CORE_ERROR_FAILED, text.c_str());
  gst_element_post_message(GST_ELEMENT(bin), gst_message_new_error(GST_OBJECT(bin), error, text.c_str()));
  g_error_free(error);
}

bool HasOwnAppsink(const SourceUri& uri) {
  return uri.kind == SourceKind::kPipeline && absl::StrContains(uri.location, "appsink");
}

std::string DescriptionOf(const SourceUri& uri, const SourceOptions& options) {
  switch (uri.kind) {
    case SourceKind::kV4l2: return absl::StrCat("v4l2src name=src ! decodebin ! ", Tail(options.target));
    case SourceKind::kRtsp:
      return absl::StrCat("rtspsrc name=src latency=", options.rtsp_latency_ms, " ! decodebin ! ",
                          Tail(options.target));
    case SourceKind::kFile:
    case SourceKind::kHttp: return absl::StrCat("uridecodebin name=src ! ", Tail(options.target));
    case SourceKind::kTestPattern: {
      const TestPatternSpec& t = uri.test;
      return absl::StrCat("videotestsrc name=src is-live=", t.live ? "true" : "false", " pattern=", t.pattern,
                          " num-buffers=", t.num_buffers, " ! video/x-raw,width=", t.width, ",height=", t.height,
                          ",framerate=", t.fps, "/1 ! ", Tail(options.target));
    }
    case SourceKind::kPipeline:
      // A description with its own appsink (named "sink") is used as it is.
      if (HasOwnAppsink(uri)) return uri.location;
      return absl::StrCat(uri.location, " ! ", Tail(options.target));
  }
  return "";
}

// Live: keep only the newest frame. Finite: keep every frame and let the appsink push back.
void TuneForLiveness(GstElement* pipeline, GstAppSink* sink, bool live) {
  gst_app_sink_set_drop(sink, live ? TRUE : FALSE);
  gst_app_sink_set_max_buffers(sink, live ? 1 : 2);
  if (GstElement* queue = gst_bin_get_by_name(GST_BIN(pipeline), "ingest_queue"); queue != nullptr) {
    if (live) {
      gst_util_set_object_arg(G_OBJECT(queue), "leaky", "downstream");
      g_object_set(queue, "max-size-buffers", 1u, "max-size-bytes", 0u, "max-size-time", guint64{0}, nullptr);
    }
    gst_object_unref(queue);
  }
}

void SetSourceLocation(GstElement* pipeline, const SourceUri& uri) {
  const char* property = nullptr;
  switch (uri.kind) {
    case SourceKind::kV4l2: property = "device"; break;
    case SourceKind::kRtsp: property = "location"; break;
    case SourceKind::kFile:
    case SourceKind::kHttp: property = "uri"; break;
    default: return;
  }
  GstElement* src = gst_bin_get_by_name(GST_BIN(pipeline), "src");
  CHECK(src != nullptr) << "the built pipeline lost its source element";
  g_object_set(src, property, uri.location.c_str(), nullptr);
  gst_object_unref(src);
}

absl::Status InstallSizeGuard(GstElement* pipeline, SizeGuard* guard) {
  GstElement* element = gst_bin_get_by_name(GST_BIN(pipeline), "convert");
  if (element == nullptr) element = gst_bin_get_by_name(GST_BIN(pipeline), "sink");
  if (element == nullptr) return absl::InvalidArgumentError("the pipeline has no element named 'sink'");
  GstPad* pad = gst_element_get_static_pad(element, "sink");
  gst_object_unref(element);
  if (pad == nullptr) return absl::InvalidArgumentError("the element checking the frame size has no sink pad");
  gst_pad_add_probe(pad, static_cast<GstPadProbeType>(GST_PAD_PROBE_TYPE_EVENT_DOWNSTREAM | GST_PAD_PROBE_TYPE_BUFFER),
                    &SizeGuard::Probe, guard, nullptr);
  gst_object_unref(pad);
  return absl::OkStatus();
}

// Every element of a built (not yet started) pipeline, inside bins too, against the policy's
// allow-list; PERMISSION_DENIED names the first one refused.
absl::Status CheckElements(GstBin* bin, const SourcePolicy& policy, bool with_tail) {
  GstIterator* it = gst_bin_iterate_recurse(bin);
  GValue item = G_VALUE_INIT;
  absl::Status status = absl::OkStatus();
  bool done = false;
  while (!done && status.ok()) {
    switch (gst_iterator_next(it, &item)) {
      case GST_ITERATOR_OK: {
        GstElement* child = GST_ELEMENT(g_value_get_object(&item));
        GstElementFactory* factory = gst_element_get_factory(child);
        const std::string name = factory != nullptr ? GST_OBJECT_NAME(factory) : "(no factory)";
        if (!(with_tail && IsTailElement(child)) && !policy.AllowsElement(name)) {
          status = absl::PermissionDeniedError(absl::StrCat(
              "the element '", name, "' is not allowed in gst: pipelines on this server (--ingest-gst-elements)"));
        }
        g_value_reset(&item);
        break;
      }
      case GST_ITERATOR_RESYNC: gst_iterator_resync(it); break;
      case GST_ITERATOR_ERROR:
        status = absl::InternalError("cannot list the pipeline's elements");
        done = true;
        break;
      case GST_ITERATOR_DONE: done = true; break;
    }
  }
  g_value_unset(&item);
  gst_iterator_free(it);
  return status;
}

// Builds and starts the pipeline of `uri`; `live` says how it was tuned. Errors carry no URI.
absl::StatusOr<std::unique_ptr<Pipeline>> StartPipeline(const SourceUri& uri, const SourceOptions& options,
                                                        SizeGuard* guard, bool& live) {
  const std::string description = DescriptionOf(uri, options);
  GError* error = nullptr;
  GstElement* element = gst_parse_launch(description.c_str(), &error);
  if (error != nullptr || element == nullptr) {
    const std::string message = error != nullptr ? error->message : "unknown error";
    if (error != nullptr) g_error_free(error);
    if (element != nullptr) gst_object_unref(element);
    return absl::InvalidArgumentError(absl::StrCat("cannot build the pipeline '", description, "': ", message));
  }
  auto p = std::make_unique<Pipeline>();
  p->pipeline = element;
  if (!GST_IS_PIPELINE(element)) return absl::InvalidArgumentError("the description is not a pipeline");
  if (uri.kind == SourceKind::kPipeline && options.policy != nullptr && options.policy->restricts_elements()) {
    MARRT_RETURN_IF_ERROR(CheckElements(GST_BIN(element), *options.policy, !HasOwnAppsink(uri)));
    g_signal_connect(element, "deep-element-added", G_CALLBACK(RefuseDynamicSinks), nullptr);
  }
  GstElement* sink = gst_bin_get_by_name(GST_BIN(element), "sink");
  if (sink == nullptr || !GST_IS_APP_SINK(sink)) {
    if (sink != nullptr) gst_object_unref(sink);
    return absl::InvalidArgumentError("the pipeline has no appsink named 'sink'");
  }
  p->sink = GST_APP_SINK(sink);
  p->bus = gst_element_get_bus(element);
  // Sizes beyond the limits cannot negotiate, so no element upstream allocates frames for them.
  GstCaps* caps = gst_caps_new_simple("video/x-raw", "format", G_TYPE_STRING, FormatOf(options.target), "width",
                                      GST_TYPE_INT_RANGE, 1, options.limits.max_width, "height", GST_TYPE_INT_RANGE, 1,
                                      options.limits.max_height, nullptr);
  gst_app_sink_set_caps(p->sink, caps);
  gst_caps_unref(caps);
  g_object_set(sink, "sync", FALSE, nullptr);
  SetSourceLocation(element, uri);
  MARRT_RETURN_IF_ERROR(InstallSizeGuard(element, guard));

  live = uri.live;
  if (uri.kind != SourceKind::kPipeline) TuneForLiveness(element, p->sink, live);
  // Through PAUSED first: only that transition tells a live pipeline (NO_PREROLL) from one that
  // prerolls.
  GstStateChangeReturn ret = gst_element_set_state(element, GST_STATE_PAUSED);
  const bool no_preroll = ret == GST_STATE_CHANGE_NO_PREROLL;
  if (ret != GST_STATE_CHANGE_FAILURE) ret = gst_element_set_state(element, GST_STATE_PLAYING);
  if (ret == GST_STATE_CHANGE_FAILURE) {
    GstMessage* message = gst_bus_pop_filtered(p->bus, GST_MESSAGE_ERROR);
    if (message == nullptr) return absl::UnavailableError("the pipeline refused to start");
    absl::Status status = StatusOfErrorMessage(message);
    gst_message_unref(message);
    return status;
  }
  if (uri.kind == SourceKind::kPipeline) {
    live = no_preroll;
    TuneForLiveness(element, p->sink, live);
  }
  return p;
}

// The sample as an owned image plus its timestamp (see CapturedFrame::timestamp_s).
absl::StatusOr<CapturedFrame> FrameOfSample(GstSample* sample, GstElement* pipeline, bool live, DecodeTarget target) {
  GstVideoInfo info;
  GstCaps* caps = gst_sample_get_caps(sample);
  GstBuffer* buffer = gst_sample_get_buffer(sample);
  if (caps == nullptr || buffer == nullptr || !gst_video_info_from_caps(&info, caps)) {
    return absl::InternalError("appsink delivered a sample without video caps");
  }
  GstVideoFrame video;
  if (!gst_video_frame_map(&video, &info, buffer, GST_MAP_READ)) return absl::InternalError("cannot map a frame");
  const int type = target == DecodeTarget::kGray ? CV_8UC1 : CV_8UC3;
  CapturedFrame frame;
  frame.image =
      cv::Mat(GST_VIDEO_FRAME_HEIGHT(&video), GST_VIDEO_FRAME_WIDTH(&video), type,
              GST_VIDEO_FRAME_PLANE_DATA(&video, 0), static_cast<size_t>(GST_VIDEO_FRAME_PLANE_STRIDE(&video, 0)))
          .clone();
  gst_video_frame_unmap(&video);
  const GstClockTime pts = GST_BUFFER_PTS(buffer);
  if (GST_CLOCK_TIME_IS_VALID(pts)) {
    GstClockTime t = pts;
    if (live) {
      const GstSegment* segment = gst_sample_get_segment(sample);
      const GstClockTime running =
          segment != nullptr ? gst_segment_to_running_time(segment, GST_FORMAT_TIME, pts) : pts;
      if (GST_CLOCK_TIME_IS_VALID(running)) t = running + gst_element_get_base_time(pipeline);
    }
    frame.timestamp_s = static_cast<double>(t) / GST_SECOND;
  }
  return frame;
}

}  // namespace

struct GstFrameSource::Impl {
  enum class Phase { kRunning, kWaitingToReconnect, kEnded, kFailed };
  enum class Poll { kFrame, kEnd, kRecoverable, kFatal, kIdle };

  SourceUri uri;
  SourceOptions options;
  SourceStats stats;
  SizeGuard guard;
  std::unique_ptr<Pipeline> pipeline;  // after guard: the probe points at it
  Phase phase = Phase::kRunning;
  absl::Status final_status;
  std::optional<CapturedFrame> pending;  // the first frame, taken by Open()
  Clock::time_point next_attempt, outage_start, last_progress;
  bool in_outage = false;
  int consecutive_attempts = 0;
  int connection = 0;
  int64_t next_index = 0;

  Impl(SourceUri u, const SourceOptions& o) : uri(std::move(u)), options(o), guard(o.limits) {}

  absl::Status Start() {
    bool live = false;
    absl::StatusOr<std::unique_ptr<Pipeline>> started = StartPipeline(uri, options, &guard, live);
    if (!started.ok()) return started.status();
    pipeline = std::move(*started);
    stats.live = live;
    last_progress = Clock::now();
    phase = Phase::kRunning;
    return absl::OkStatus();
  }

  // Waits up to `slice` for one event of the running pipeline.
  // The first ERROR message on the bus, if any, as `error`.
  bool PopError(absl::Status& error) {
    GstMessage* message = gst_bus_pop_filtered(pipeline->bus, GST_MESSAGE_ERROR);
    if (message == nullptr) return false;
    error = StatusOfErrorMessage(message);
    if (uri.kind == SourceKind::kHttp && IsGenericFlowError(message)) error = ExplainHttpFailure(uri, error);
    gst_message_unref(message);
    if (absl::StrContains(error.message(), "not-negotiated")) {
      error = absl::Status(error.code(),
                           absl::StrCat("the frames cannot be negotiated within the maximum ", options.limits.max_width,
                                        "x", options.limits.max_height,
                                        " (larger, or a format that cannot be converted): ", error.message()));
    }
    return true;
  }

  Poll PollOnce(Clock::duration slice, CapturedFrame& frame, absl::Status& error) {
    if (error = guard.error(); !error.ok()) return Poll::kFatal;
    if (PopError(error)) return Poll::kRecoverable;
    const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(std::max(slice, Clock::duration::zero()));
    GstSample* sample = gst_app_sink_try_pull_sample(pipeline->sink, static_cast<GstClockTime>(ns.count()));
    if (sample != nullptr) {
      absl::StatusOr<CapturedFrame> converted = FrameOfSample(sample, pipeline->pipeline, stats.live, options.target);
      gst_sample_unref(sample);
      if (!converted.ok()) {
        error = converted.status();
        return Poll::kFatal;
      }
      frame = std::move(*converted);
      return Poll::kFrame;
    }
    if (error = guard.error(); !error.ok()) return Poll::kFatal;
    if (gst_app_sink_is_eos(pipeline->sink)) {
      // An element that fails (a size that cannot be negotiated) posts its error, then EOS.
      if (PopError(error)) return Poll::kRecoverable;
      return Poll::kEnd;
    }
    return Poll::kIdle;
  }

  absl::Status Fail(const absl::Status& cause) {
    pipeline.reset();
    phase = Phase::kFailed;
    final_status = WithUri(uri.uri, cause);
    return final_status;
  }

  // Tears the live pipeline down and schedules the next attempt; an error when giving up.
  absl::Status ScheduleReconnect(const absl::Status& cause) {
    pipeline.reset();
    stats.last_error = std::string(cause.message());
    const Clock::time_point now = Clock::now();
    if (!in_outage) {
      in_outage = true;
      outage_start = now;
    }
    if (!options.live_reconnect) return Fail(cause);
    if (options.max_consecutive_reconnects > 0 && consecutive_attempts >= options.max_consecutive_reconnects) {
      return Fail(absl::UnavailableError(
          absl::StrCat("gave up after ", consecutive_attempts, " reconnect attempts; last error: ", cause.message())));
    }
    const double backoff =
        std::min(options.reconnect_backoff_max_s,
                 options.reconnect_backoff_initial_s * std::pow(2.0, std::min(consecutive_attempts, 30)));
    ++consecutive_attempts;
    next_attempt = now + Seconds(backoff);
    phase = Phase::kWaitingToReconnect;
    LOG(WARNING) << "source '" << uri.uri << "': " << cause.message() << "; reconnect attempt " << consecutive_attempts
                 << " in " << backoff << " s";
    return absl::OkStatus();
  }

  CapturedFrame Deliver(CapturedFrame frame) {
    if (in_outage) {
      in_outage = false;
      ++stats.reconnects;
      ++connection;
      stats.last_outage_s = ToSeconds(Clock::now() - outage_start);
      LOG(INFO) << "source '" << uri.uri << "': frames flow again after " << stats.last_outage_s << " s";
    }
    consecutive_attempts = 0;
    last_progress = Clock::now();
    frame.index = next_index++;
    frame.connection = connection;
    ++stats.frames_delivered;
    return frame;
  }

  absl::StatusOr<std::optional<CapturedFrame>> Next(double timeout_s) {
    if (pending.has_value()) {
      std::optional<CapturedFrame> out = std::move(pending);
      pending.reset();
      return out;
    }
    const Clock::time_point deadline = Clock::now() + Seconds(std::max(timeout_s, 0.0));
    while (true) {
      switch (phase) {
        case Phase::kEnded: return std::optional<CapturedFrame>();
        case Phase::kFailed: return final_status;
        case Phase::kWaitingToReconnect: {
          if (Clock::now() < next_attempt) {
            std::this_thread::sleep_until(std::min(next_attempt, deadline));
            if (Clock::now() >= deadline && Clock::now() < next_attempt) return TimedOut(timeout_s);
            continue;
          }
          ++stats.reconnect_attempts;
          if (absl::Status started = Start(); !started.ok()) {
            MARRT_RETURN_IF_ERROR(ScheduleReconnect(started));
          }
          continue;
        }
        case Phase::kRunning: break;
      }
      CapturedFrame frame;
      absl::Status error;
      const Clock::time_point now = Clock::now();
      switch (PollOnce(std::min<Clock::duration>(deadline - now, std::chrono::milliseconds(50)), frame, error)) {
        case Poll::kFrame: return std::optional<CapturedFrame>(Deliver(std::move(frame)));
        case Poll::kEnd:
          if (stats.live) {
            MARRT_RETURN_IF_ERROR(ScheduleReconnect(absl::UnavailableError("the live stream ended")));
            continue;
          }
          pipeline.reset();
          phase = Phase::kEnded;
          return std::optional<CapturedFrame>();
        case Poll::kRecoverable:
          if (stats.live) {
            MARRT_RETURN_IF_ERROR(ScheduleReconnect(error));
            continue;
          }
          return Fail(error);
        case Poll::kFatal: return Fail(error);
        case Poll::kIdle: break;
      }
      if (stats.live && Clock::now() - last_progress > Seconds(options.live_stall_timeout_s)) {
        MARRT_RETURN_IF_ERROR(ScheduleReconnect(
            absl::UnavailableError(absl::StrCat("no frame for ", options.live_stall_timeout_s, " s"))));
        continue;
      }
      if (Clock::now() >= deadline) return TimedOut(timeout_s);
    }
  }

  absl::Status TimedOut(double timeout_s) const {
    return absl::DeadlineExceededError(absl::StrCat(
        "source '", uri.uri, "': no frame within ", timeout_s, " s",
        phase == Phase::kWaitingToReconnect ? absl::StrCat(" (reconnecting, attempt ", consecutive_attempts, ")")
                                            : ""));
  }

  // Open's wait for the first frame: no reconnects, every failure is final.
  absl::Status AwaitFirstFrame() {
    const Clock::time_point deadline = Clock::now() + Seconds(options.first_frame_timeout_s);
    while (true) {
      CapturedFrame frame;
      absl::Status error;
      switch (
          PollOnce(std::min<Clock::duration>(deadline - Clock::now(), std::chrono::milliseconds(50)), frame, error)) {
        case Poll::kFrame: pending = Deliver(std::move(frame)); return absl::OkStatus();
        case Poll::kEnd:
          if (stats.live) return Fail(absl::UnavailableError("the live stream ended before its first frame"));
          pipeline.reset();
          phase = Phase::kEnded;
          return absl::OkStatus();
        case Poll::kRecoverable:
        case Poll::kFatal: return Fail(error);
        case Poll::kIdle: break;
      }
      if (Clock::now() >= deadline) {
        return Fail(absl::DeadlineExceededError(
            absl::StrCat("no frame within first_frame_timeout_s = ", options.first_frame_timeout_s, " s")));
      }
    }
  }
};

GstFrameSource::GstFrameSource(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
GstFrameSource::~GstFrameSource() = default;

absl::StatusOr<std::unique_ptr<GstFrameSource>> GstFrameSource::Open(const std::string& uri,
                                                                     const SourceOptions& options) {
  MARRT_RETURN_IF_ERROR(options.Check());
  MARRT_RETURN_IF_ERROR(EnsureGstreamerInitialized());
  MARRT_ASSIGN_OR_RETURN(SourceUri parsed, ParseSourceUri(uri));
  if (parsed.kind == SourceKind::kTestPattern &&
      (parsed.test.width > options.limits.max_width || parsed.test.height > options.limits.max_height)) {
    return WithUri(uri, absl::InvalidArgumentError(absl::StrCat(
                            "frame size ", parsed.test.width, "x", parsed.test.height, " exceeds the maximum ",
                            options.limits.max_width, "x", options.limits.max_height)));
  }
  auto impl = std::make_unique<Impl>(std::move(parsed), options);
  if (absl::Status started = impl->Start(); !started.ok()) return WithUri(uri, started);
  MARRT_RETURN_IF_ERROR(impl->AwaitFirstFrame());
  return std::unique_ptr<GstFrameSource>(new GstFrameSource(std::move(impl)));
}

absl::StatusOr<std::optional<CapturedFrame>> GstFrameSource::Next(double timeout_s) { return impl_->Next(timeout_s); }
const SourceStats& GstFrameSource::stats() const { return impl_->stats; }
const SourceUri& GstFrameSource::uri() const { return impl_->uri; }

}  // namespace marrt
