// Register (thesis 4.5.1): depth maps as they travel to clients.
//   kPng16Mm    16-bit grey PNG, value = depth x 1000 rounded (millimetres when the map is
//               metric, thousandths of a map unit otherwise), 0 = unknown; depths beyond 65.535
//               units are clamped to 65535.
//   kFloat32    raw little-endian float32, row-major, depth in metres / map units, NaN = unknown.
#pragma once

#include <string>

#include <opencv2/core.hpp>

#include "absl/status/statusor.h"

namespace marrt {

enum class DepthEncoding { kPng16Mm, kFloat32 };

// `depth`: CV_32F, 0 = unknown.
absl::StatusOr<std::string> EncodeDepth(const cv::Mat& depth, DepthEncoding encoding);
// The inverse (for clients and tests): CV_32F, 0 = unknown. InvalidArgument on a bad payload.
absl::StatusOr<cv::Mat> DecodeDepth(const std::string& data, DepthEncoding encoding, int width, int height);

}  // namespace marrt
