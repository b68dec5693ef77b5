#include "server/core/register/jpeg_encoder.h"

#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "absl/strings/str_cat.h"
#include "server/core/util/field_error.h"

namespace marrt {

absl::StatusOr<std::string> EncodeJpeg(const cv::Mat& bgr, int quality) {
  if (bgr.empty() || bgr.type() != CV_8UC3) return InvalidField("bgr", "must be a non-empty CV_8UC3 image");
  if (quality < 1 || quality > 100) return InvalidField("quality", absl::StrCat("must be in [1, 100], got ", quality));
  std::vector<uchar> bytes;
  try {
    if (!cv::imencode(".jpg", bgr, bytes, {cv::IMWRITE_JPEG_QUALITY, quality})) {
      return absl::InternalError("cv::imencode(.jpg) failed");
    }
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat("cv::imencode(.jpg): ", e.what()));
  }
  return std::string(bytes.begin(), bytes.end());
}

}  // namespace marrt
