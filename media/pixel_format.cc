#include "media/pixel_format.h"

#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "server/core/util/field_error.h"
#include "server/core/util/status_macros.h"

namespace marrt {
namespace {

bool IsBayer(PixelFormat f) {
  return f == PixelFormat::kBayerRggb8 || f == PixelFormat::kBayerBggr8 || f == PixelFormat::kBayerGrbg8 ||
         f == PixelFormat::kBayerGbrg8;
}

// OpenCV names Bayer patterns by the second row's first two pixels; these map the
// top-left 2x2 pattern (the V4L2/GStreamer naming) onto OpenCV's codes.
int BayerCode(PixelFormat f, bool to_gray) {
  switch (f) {
    case PixelFormat::kBayerRggb8: return to_gray ? cv::COLOR_BayerBG2GRAY : cv::COLOR_BayerBG2BGR;
    case PixelFormat::kBayerBggr8: return to_gray ? cv::COLOR_BayerRG2GRAY : cv::COLOR_BayerRG2BGR;
    case PixelFormat::kBayerGrbg8: return to_gray ? cv::COLOR_BayerGB2GRAY : cv::COLOR_BayerGB2BGR;
    case PixelFormat::kBayerGbrg8: return to_gray ? cv::COLOR_BayerGR2GRAY : cv::COLOR_BayerGR2BGR;
    default: return -1;
  }
}

int Stride(const RawImageView& image) {
  return image.stride > 0 ? image.stride : PackedRowBytes(image.format, image.width);
}

// Rows of `stride` bytes the buffer must hold.
int64_t RequiredRows(const RawImageView& image) {
  return image.format == PixelFormat::kNv12 ? image.height + image.height / 2 : image.height;
}

// A cv::Mat header over the client's buffer (no copy). Valid only after ValidateRawImage.
cv::Mat Wrap(const RawImageView& image) {
  auto* data = const_cast<uint8_t*>(image.data);
  const size_t step = static_cast<size_t>(Stride(image));
  switch (image.format) {
    case PixelFormat::kGray8: return cv::Mat(image.height, image.width, CV_8UC1, data, step);
    case PixelFormat::kRgb8:
    case PixelFormat::kBgr8: return cv::Mat(image.height, image.width, CV_8UC3, data, step);
    case PixelFormat::kYuyv: return cv::Mat(image.height, image.width, CV_8UC2, data, step);
    case PixelFormat::kNv12: return cv::Mat(image.height + image.height / 2, image.width, CV_8UC1, data, step);
    default: return cv::Mat(image.height, image.width, CV_8UC1, data, step);  // Bayer
  }
}

}  // namespace

const char* PixelFormatName(PixelFormat format) {
  switch (format) {
    case PixelFormat::kGray8: return "GRAY8";
    case PixelFormat::kRgb8: return "RGB8";
    case PixelFormat::kBgr8: return "BGR8";
    case PixelFormat::kNv12: return "NV12";
    case PixelFormat::kYuyv: return "YUYV";
    case PixelFormat::kBayerRggb8: return "BAYER_RGGB8";
    case PixelFormat::kBayerBggr8: return "BAYER_BGGR8";
    case PixelFormat::kBayerGrbg8: return "BAYER_GRBG8";
    case PixelFormat::kBayerGbrg8: return "BAYER_GBRG8";
  }
  return "UNKNOWN";
}

absl::Status ImageLimits::Check() const {
  if (max_width <= 0) return absl::InvalidArgumentError("image_limits.max_width must be positive");
  if (max_height <= 0) return absl::InvalidArgumentError("image_limits.max_height must be positive");
  return absl::OkStatus();
}

int PackedRowBytes(PixelFormat format, int width) {
  switch (format) {
    case PixelFormat::kRgb8:
    case PixelFormat::kBgr8: return 3 * width;
    case PixelFormat::kYuyv: return 2 * width;
    default: return width;  // GRAY8, NV12 (Y plane), Bayer
  }
}

absl::Status ValidateRawImage(const RawImageView& image, const ImageLimits& limits, const std::string& field) {
  if (image.width <= 0 || image.height <= 0) {
    return InvalidField(absl::StrCat(field, image.width <= 0 ? ".width" : ".height"),
                        absl::StrCat("must be positive, got ", image.width, "x", image.height));
  }
  if (image.width > limits.max_width || image.height > limits.max_height) {
    return InvalidField(absl::StrCat(field, image.width > limits.max_width ? ".width" : ".height"),
                        absl::StrCat(image.width, "x", image.height, " exceeds the server's maximum ", limits.max_width,
                                     "x", limits.max_height));
  }
  const bool needs_even =
      image.format == PixelFormat::kNv12 || image.format == PixelFormat::kYuyv || IsBayer(image.format);
  if (needs_even && (image.width % 2 != 0 || (image.format != PixelFormat::kYuyv && image.height % 2 != 0))) {
    return InvalidField(absl::StrCat(field, ".width"),
                        absl::StrCat(PixelFormatName(image.format), " needs an even width",
                                     image.format == PixelFormat::kYuyv ? "" : " and height", ", got ", image.width,
                                     "x", image.height));
  }
  const int packed = PackedRowBytes(image.format, image.width);
  if (image.stride != 0 && image.stride < packed) {
    return InvalidField(absl::StrCat(field, ".stride"),
                        absl::StrCat(image.stride, " is smaller than a ", PixelFormatName(image.format),
                                     " row of width ", image.width, " (", packed, " bytes)"));
  }
  const int64_t stride = Stride(image);
  const int64_t rows = RequiredRows(image);
  // The last row need only hold its pixels, not the padding.
  const int64_t required = stride * (rows - 1) + packed;
  if (image.data == nullptr || static_cast<int64_t>(image.size) < required) {
    return InvalidField(
        absl::StrCat(field, ".data"),
        absl::StrCat("holds ", image.size, " bytes but ", PixelFormatName(image.format), " ", image.width, "x",
                     image.height, " with stride ", stride, " needs ", required, " (truncated buffer)"));
  }
  return absl::OkStatus();
}

absl::StatusOr<cv::Mat> ConvertToGray(const RawImageView& image, const ImageLimits& limits, const std::string& field) {
  MARRT_RETURN_IF_ERROR(ValidateRawImage(image, limits, field));
  const cv::Mat src = Wrap(image);
  cv::Mat gray;
  switch (image.format) {
    case PixelFormat::kGray8: src.copyTo(gray); break;
    case PixelFormat::kRgb8: cv::cvtColor(src, gray, cv::COLOR_RGB2GRAY); break;
    case PixelFormat::kBgr8: cv::cvtColor(src, gray, cv::COLOR_BGR2GRAY); break;
    case PixelFormat::kNv12: src.rowRange(0, image.height).copyTo(gray); break;  // luma plane
    case PixelFormat::kYuyv: cv::cvtColor(src, gray, cv::COLOR_YUV2GRAY_YUYV); break;
    default: cv::cvtColor(src, gray, BayerCode(image.format, /*to_gray=*/true)); break;
  }
  return gray;
}

absl::StatusOr<cv::Mat> ConvertToBgr(const RawImageView& image, const ImageLimits& limits, const std::string& field) {
  MARRT_RETURN_IF_ERROR(ValidateRawImage(image, limits, field));
  const cv::Mat src = Wrap(image);
  cv::Mat bgr;
  switch (image.format) {
    case PixelFormat::kGray8: cv::cvtColor(src, bgr, cv::COLOR_GRAY2BGR); break;
    case PixelFormat::kRgb8: cv::cvtColor(src, bgr, cv::COLOR_RGB2BGR); break;
    case PixelFormat::kBgr8: src.copyTo(bgr); break;
    case PixelFormat::kNv12: cv::cvtColor(src, bgr, cv::COLOR_YUV2BGR_NV12); break;
    case PixelFormat::kYuyv: cv::cvtColor(src, bgr, cv::COLOR_YUV2BGR_YUYV); break;
    default: cv::cvtColor(src, bgr, BayerCode(image.format, /*to_gray=*/false)); break;
  }
  return bgr;
}

}  // namespace marrt
