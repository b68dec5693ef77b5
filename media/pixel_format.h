// Image Format Converter (IFoCo, thesis 4.2.3 / 5.2.3): the raw pixel layouts a camera may
// deliver, validated against their declared size before any conversion. Conversion to GRAY8
// for tracking (and BGR8 for compositing) is O(w·h) with a small constant per pixel.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include <opencv2/core.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace marrt {

enum class PixelFormat {
  kGray8,
  kRgb8,
  kBgr8,
  kNv12,
  kYuyv,
  kBayerRggb8,
  kBayerBggr8,
  kBayerGrbg8,
  kBayerGbrg8,
};

const char* PixelFormatName(PixelFormat format);

// A view of client memory; nothing is copied until conversion.
struct RawImageView {
  PixelFormat format = PixelFormat::kGray8;
  int width = 0;
  int height = 0;
  int stride = 0;  // bytes per row; 0 = tightly packed
  const uint8_t* data = nullptr;
  size_t size = 0;
};

struct ImageLimits {
  int max_width = 8192;
  int max_height = 8192;
  absl::Status Check() const;
};

// Bytes per row when tightly packed (for NV12: of the Y plane).
int PackedRowBytes(PixelFormat format, int width);

// Checks dimensions, stride and buffer size. `field` prefixes error messages ("frame.raw").
absl::Status ValidateRawImage(const RawImageView& image, const ImageLimits& limits, const std::string& field);

// Converts to a freshly allocated 8-bit grey image (validates first).
absl::StatusOr<cv::Mat> ConvertToGray(const RawImageView& image, const ImageLimits& limits, const std::string& field);

// Converts to a freshly allocated BGR8 image (validates first).
absl::StatusOr<cv::Mat> ConvertToBgr(const RawImageView& image, const ImageLimits& limits, const std::string& field);

}  // namespace marrt
