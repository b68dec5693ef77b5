// Argument checks shared by the Pre-processor modules (thesis 4.2), so each names the bad field
// the same way (server/core/util/field_error.h): image type checks and the prefixing of a nested
// options struct's field ("disparity.search_radius_px"). Header-only, O(1).
#pragma once

#include <string>

#include <opencv2/core.hpp>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/string_view.h"
#include "server/core/util/field_error.h"

namespace marrt {

// OK for a non-empty CV_8UC1 image, else InvalidField(field, ...).
inline absl::Status RequireGray8(const cv::Mat& image, absl::string_view field) {
  if (image.empty() || image.type() != CV_8UC1) {
    return InvalidField(field, absl::StrCat("must be a non-empty CV_8UC1 image, got ", image.cols, "x", image.rows,
                                            " of type ", image.type()));
  }
  return absl::OkStatus();
}

// OK for a non-empty CV_8UC1 or CV_32FC1 image, else InvalidField(field, ...).
inline absl::Status RequireGray8Or32F(const cv::Mat& image, absl::string_view field) {
  if (image.empty() || (image.type() != CV_8UC1 && image.type() != CV_32FC1)) {
    return InvalidField(field, absl::StrCat("must be a non-empty CV_8UC1 or CV_32FC1 image, got ", image.cols, "x",
                                            image.rows, " of type ", image.type()));
  }
  return absl::OkStatus();
}

}  // namespace marrt
