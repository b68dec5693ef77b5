// Pre-processor input (thesis 4.2.1, FraGra, client-pushed frames): decodes JPEG (libjpeg-turbo)
// and PNG frames into the 8-bit grey image the tracker needs (or BGR for compositing). The
// declared size in the header is checked against the session's size and the server's maximum
// before any pixel is decoded; truncated or corrupt data is an error, never a half-grey frame.
// Complexity: O(w·h).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include <opencv2/core.hpp>

#include "absl/status/statusor.h"
#include "media/pixel_format.h"

namespace marrt {

enum class ImageCodec { kJpeg, kPng };
enum class DecodeTarget { kGray, kBgr };

struct ImageHeader {
  int width = 0;
  int height = 0;
};

// Reads only the header: the declared size.
absl::StatusOr<ImageHeader> PeekImageHeader(ImageCodec codec, const uint8_t* data, size_t size,
                                            const std::string& field);

// Decodes; `limits` bound the declared size before decoding. `field` prefixes error messages.
absl::StatusOr<cv::Mat> DecodeImage(ImageCodec codec, const uint8_t* data, size_t size, DecodeTarget target,
                                    const ImageLimits& limits, const std::string& field);

}  // namespace marrt
