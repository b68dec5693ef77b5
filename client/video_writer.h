// Writes the composited frames a session sends back (JPEG) into a video file through GStreamer:
//   .mp4   decoded and re-encoded as H.264 (openh264enc) in MP4 (mp4mux);
//   .avi   the JPEGs as sent, as Motion-JPEG in AVI (avimux), no re-encoding.
// Frames are timed at `fps` in the order written. Close() sends end-of-stream and waits for the
// file to be finished; a writer destroyed without Close() still closes the file.
#pragma once

#include <memory>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

typedef struct _GstElement GstElement;  // NOLINT(bugprone-reserved-identifier): GStreamer's own name

namespace marrt::client {

class VideoWriter {
 public:
  // InvalidArgument for another extension or a bad fps; Unavailable when the GStreamer elements
  // are missing (the message names them) or the file cannot be opened.
  static absl::StatusOr<std::unique_ptr<VideoWriter>> Open(const std::string& path, double fps);
  ~VideoWriter();
  VideoWriter(const VideoWriter&) = delete;
  VideoWriter& operator=(const VideoWriter&) = delete;

  absl::Status Write(const std::string& jpeg);
  absl::Status Close();
  int frames() const { return frames_; }

 private:
  VideoWriter() = default;

  std::string path_;
  double fps_ = 30.0;
  GstElement* pipeline_ = nullptr;
  GstElement* appsrc_ = nullptr;
  int frames_ = 0;
  bool closed_ = false;
};

}  // namespace marrt::client
