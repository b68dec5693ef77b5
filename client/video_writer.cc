#include "client/video_writer.h"

#include <filesystem>

#include <gst/app/gstappsrc.h>
#include <gst/gst.h>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "media/gst_runtime.h"

namespace marrt::client {

absl::StatusOr<std::unique_ptr<VideoWriter>> VideoWriter::Open(const std::string& path, double fps) {
  if (!(fps > 0.0 && fps <= 1000.0)) return absl::InvalidArgumentError("--fps must lie in (0, 1000] for a video");
  std::string tail;
  if (absl::EndsWith(path, ".mp4")) {
    tail = "jpegdec ! videoconvert ! openh264enc ! h264parse ! mp4mux";
  } else if (absl::EndsWith(path, ".avi")) {
    tail = "avimux";
  } else {
    return absl::InvalidArgumentError(absl::StrCat("--composite_video: '", path, "' must end in .mp4 or .avi"));
  }
  if (absl::Status st = EnsureGstreamerInitialized(); !st.ok()) return st;
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  std::error_code ec;
  if (!parent.empty()) std::filesystem::create_directories(parent, ec);
  if (ec)
    return absl::UnavailableError(
        absl::StrCat("--composite_video: cannot create ", parent.string(), ": ", ec.message()));
  std::unique_ptr<VideoWriter> writer(new VideoWriter());
  writer->path_ = path;
  writer->fps_ = fps;
  const std::string description = absl::StrCat("appsrc name=src format=time is-live=false block=true ! jpegparse ! ",
                                               tail, " ! filesink name=sink");
  GError* error = nullptr;
  writer->pipeline_ = gst_parse_launch(description.c_str(), &error);
  if (error != nullptr) {
    const std::string message = error->message;
    g_error_free(error);
    if (writer->pipeline_ != nullptr) gst_object_unref(writer->pipeline_);
    writer->pipeline_ = nullptr;
    return absl::UnavailableError(
        absl::StrCat("--composite_video: GStreamer cannot build '", description, "': ", message));
  }
  GstElement* sink = gst_bin_get_by_name(GST_BIN(writer->pipeline_), "sink");
  g_object_set(sink, "location", path.c_str(), nullptr);
  gst_object_unref(sink);
  writer->appsrc_ = gst_bin_get_by_name(GST_BIN(writer->pipeline_), "src");
  GstCaps* caps =
      gst_caps_new_simple("image/jpeg", "framerate", GST_TYPE_FRACTION, static_cast<int>(fps * 1000), 1000, nullptr);
  gst_app_src_set_caps(GST_APP_SRC(writer->appsrc_), caps);
  gst_caps_unref(caps);
  if (gst_element_set_state(writer->pipeline_, GST_STATE_PLAYING) == GST_STATE_CHANGE_FAILURE) {
    return absl::UnavailableError(absl::StrCat("--composite_video: cannot start writing '", path, "'"));
  }
  return writer;
}

absl::Status VideoWriter::Write(const std::string& jpeg) {
  if (closed_) return absl::FailedPreconditionError("the video is closed");
  GstBuffer* buffer = gst_buffer_new_allocate(nullptr, jpeg.size(), nullptr);
  gst_buffer_fill(buffer, 0, jpeg.data(), jpeg.size());
  GST_BUFFER_PTS(buffer) = static_cast<GstClockTime>(frames_ * GST_SECOND / fps_);
  GST_BUFFER_DURATION(buffer) = static_cast<GstClockTime>(GST_SECOND / fps_);
  if (gst_app_src_push_buffer(GST_APP_SRC(appsrc_), buffer) != GST_FLOW_OK) {
    return absl::UnavailableError(absl::StrCat("--composite_video: GStreamer stopped taking frames for '", path_, "'"));
  }
  ++frames_;
  return absl::OkStatus();
}

absl::Status VideoWriter::Close() {
  if (closed_) return absl::OkStatus();
  closed_ = true;
  gst_app_src_end_of_stream(GST_APP_SRC(appsrc_));
  GstBus* bus = gst_element_get_bus(pipeline_);
  GstMessage* message = gst_bus_timed_pop_filtered(bus, 30 * GST_SECOND,
                                                   static_cast<GstMessageType>(GST_MESSAGE_EOS | GST_MESSAGE_ERROR));
  absl::Status status = absl::OkStatus();
  if (message == nullptr) {
    status = absl::DeadlineExceededError(absl::StrCat("--composite_video: '", path_, "' not finished within 30 s"));
  } else if (GST_MESSAGE_TYPE(message) == GST_MESSAGE_ERROR) {
    GError* error = nullptr;
    gst_message_parse_error(message, &error, nullptr);
    status = absl::UnavailableError(absl::StrCat("--composite_video: writing '", path_, "': ", error->message));
    g_error_free(error);
  }
  if (message != nullptr) gst_message_unref(message);
  gst_object_unref(bus);
  gst_element_set_state(pipeline_, GST_STATE_NULL);
  return status;
}

VideoWriter::~VideoWriter() {
  if (pipeline_ == nullptr) return;
  if (!closed_) Close().IgnoreError();
  if (appsrc_ != nullptr) gst_object_unref(appsrc_);
  gst_object_unref(pipeline_);
}

}  // namespace marrt::client
