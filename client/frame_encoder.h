// Turns a captured image into a marrt.v1.Frame: JPEG (what a phone would send), PNG (lossless),
// or raw GRAY8/BGR8 pixels.
#pragma once

#include <string>

#include <opencv2/core.hpp>

#include "absl/status/statusor.h"
#include "marrt/v1/marrt.pb.h"

namespace marrt::client {

enum class FrameEncoding { kJpeg, kPng, kRawGray, kRawBgr };

absl::StatusOr<FrameEncoding> ParseFrameEncoding(const std::string& name);

struct FrameEncoderOptions {
  FrameEncoding encoding = FrameEncoding::kJpeg;
  int jpeg_quality = 95;
};

absl::Status EncodeFrame(const cv::Mat& image, const FrameEncoderOptions& options, v1::Frame* frame);

}  // namespace marrt::client
