// Pre-processor input (thesis 4.2.1, FraGra; the acquisition stage timed in 5.2): frames from a
// source the server opens itself — a V4L2 camera, an RTSP stream, a file or URL, a videotestsrc
// or a raw GStreamer pipeline (see source_uri.h for the URIs) — delivered as owned 8-bit BGR or
// grey images with their timestamps.
//
// Every pipeline ends in `videoconvert ! video/x-raw,format=BGR|GRAY8 ! appsink name=sink`. Live
// sources keep only the newest frame (leaky one-buffer queue, appsink drop=true max-buffers=1
// sync=false) so a slow tracker sees fresh frames rather than a growing backlog; finite sources
// (files, URLs) keep every frame, in order, and end at EOS. A live source that errors, ends or
// stalls is torn down and rebuilt with exponential backoff; a file that errors is an error.
// The frame size is checked against the maximum on the caps, before any pixel is converted.
//
// Not thread-safe: one caller (Ingest's source thread, or marrt-client) drives Next();
// GStreamer's own threads only hand it samples. Complexity: O(w·h) per frame (one conversion,
// one copy).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include <opencv2/core.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "media/image_decoder.h"
#include "media/pixel_format.h"
#include "media/source_policy.h"
#include "media/source_uri.h"

namespace marrt {

struct SourceOptions {
  ImageLimits limits;                         // larger frames are an error (not reconnected)
  DecodeTarget target = DecodeTarget::kGray;  // GRAY8 for tracking, BGR for compositing
  double first_frame_timeout_s = 10.0;        // Open() fails when no frame came by then
  bool live_reconnect = true;                 // rebuild a live source after an error, EOS or stall
  double reconnect_backoff_initial_s = 0.5;   // the first wait; doubles per failed attempt
  double reconnect_backoff_max_s = 8.0;       // the cap of the doubling
  int max_consecutive_reconnects = 20;        // attempts without a frame before giving up; 0: never give up
  double live_stall_timeout_s = 5.0;          // a live source with no frame for this long is reconnected
  int rtsp_latency_ms = 50;                   // rtspsrc jitter-buffer latency
  // The elements a gst: pipeline may hold (checked once it is built, before it starts);
  // nullptr: any. Not owned.
  const SourcePolicy* policy = nullptr;

  absl::Status Check() const;
};

struct CapturedFrame {
  cv::Mat image;  // CV_8UC1 (kGray) or CV_8UC3 BGR (kBgr), owned
  // Finite sources: the buffer PTS in stream time. Live sources: the PTS on the pipeline clock
  // (CLOCK_MONOTONIC), so timestamps keep increasing across reconnects.
  double timestamp_s = 0.0;
  int64_t index = 0;   // 0, 1, 2, … over the life of the source
  int connection = 0;  // 0 for the first pipeline, +1 per successful reconnect
};

struct SourceStats {
  bool live = false;
  int64_t frames_delivered = 0;
  int64_t reconnect_attempts = 0;  // pipelines rebuilt after the first
  int64_t reconnects = 0;          // attempts that delivered a frame again
  double last_outage_s = 0.0;      // from the failure to the first frame after it
  std::string last_error;          // the latest error, EOS or stall that caused a reconnect
};

class GstFrameSource {
 public:
  // Parses the URI, builds and starts the pipeline and waits for the first frame (or the end of
  // an empty file), up to first_frame_timeout_s. A source that cannot open is an error naming the
  // URI and GStreamer's message (for an http(s) server that cannot be reached, the connection
  // error, which souphttpsrc does not report itself); no reconnect is tried before the first frame.
  static absl::StatusOr<std::unique_ptr<GstFrameSource>> Open(const std::string& uri, const SourceOptions& options);

  ~GstFrameSource();
  GstFrameSource(const GstFrameSource&) = delete;
  GstFrameSource& operator=(const GstFrameSource&) = delete;

  // The next frame; std::nullopt at the end of a finite source (and on every call after it).
  // DeadlineExceeded when no frame came within timeout_s (a live source may be reconnecting:
  // call again). Any other error is final: the source is closed and keeps returning it.
  absl::StatusOr<std::optional<CapturedFrame>> Next(double timeout_s);

  const SourceStats& stats() const;
  const SourceUri& uri() const;

 private:
  struct Impl;
  explicit GstFrameSource(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace marrt
