#include "tests/media/gst_test_media.h"

#include <gst/gst.h>
#include <stdlib.h>

#include "absl/strings/str_cat.h"

namespace marrt::testing {

std::string RunToEos(const std::string& description, double timeout_s) {
  GError* error = nullptr;
  GstElement* pipeline = gst_parse_launch(description.c_str(), &error);
  if (error != nullptr) {
    std::string message = error->message;
    g_error_free(error);
    if (pipeline != nullptr) gst_object_unref(pipeline);
    return message;
  }
  gst_element_set_state(pipeline, GST_STATE_PLAYING);
  GstBus* bus = gst_element_get_bus(pipeline);
  GstMessage* message = gst_bus_timed_pop_filtered(bus, static_cast<GstClockTime>(timeout_s * GST_SECOND),
                                                   static_cast<GstMessageType>(GST_MESSAGE_EOS | GST_MESSAGE_ERROR));
  std::string result = message == nullptr ? "timed out" : "";
  if (message != nullptr && GST_MESSAGE_TYPE(message) == GST_MESSAGE_ERROR) {
    GError* e = nullptr;
    gst_message_parse_error(message, &e, nullptr);
    result = e->message;
    g_error_free(e);
  }
  if (message != nullptr) gst_message_unref(message);
  gst_object_unref(bus);
  gst_element_set_state(pipeline, GST_STATE_NULL);
  gst_object_unref(pipeline);
  return result;
}

std::filesystem::path MakeTempDir() {
  std::string pattern = (std::filesystem::temp_directory_path() / "marrt_gst_XXXXXX").string();
  const char* dir = mkdtemp(pattern.data());
  return dir != nullptr ? std::filesystem::path(dir) : std::filesystem::path();
}

std::string EncodeTestClip(const std::filesystem::path& file, int frames, int width, int height) {
  return RunToEos(absl::StrCat("videotestsrc num-buffers=", frames, " pattern=smpte ! video/x-raw,width=", width,
                               ",height=", height,
                               ",framerate=30/1 ! jpegenc quality=95 ! avimux ! filesink location=", file.string()),
                  20.0);
}

}  // namespace marrt::testing
