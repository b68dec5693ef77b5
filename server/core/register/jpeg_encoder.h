// Register, the Inserter's output (thesis 4.5.3): the composited frame as a baseline JPEG for the
// wire (cv::imencode over libjpeg-turbo, 4:2:0, no progressive pass). Deterministic: the same
// image and quality give the same bytes. Cost: O(W H); ~2-3 ms for 640x480 on one core.
// Thread-safe (no state).
#pragma once

#include <string>

#include <opencv2/core.hpp>

#include "absl/status/statusor.h"

namespace marrt {

// `bgr`: CV_8UC3, non-empty; `quality` in [1, 100]. Errors name "bgr" or "quality".
absl::StatusOr<std::string> EncodeJpeg(const cv::Mat& bgr, int quality);

}  // namespace marrt
