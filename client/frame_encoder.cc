#include "client/frame_encoder.h"

#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"

namespace marrt::client {

absl::StatusOr<FrameEncoding> ParseFrameEncoding(const std::string& name) {
  if (name == "jpeg") return FrameEncoding::kJpeg;
  if (name == "png") return FrameEncoding::kPng;
  if (name == "gray") return FrameEncoding::kRawGray;
  if (name == "bgr") return FrameEncoding::kRawBgr;
  return absl::InvalidArgumentError(absl::StrCat("--encoding ", name, ": expected jpeg, png, gray or bgr"));
}

absl::Status EncodeFrame(const cv::Mat& image, const FrameEncoderOptions& options, v1::Frame* frame) {
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3)) {
    return absl::InvalidArgumentError("frames must be 8-bit grey or BGR images");
  }
  switch (options.encoding) {
    case FrameEncoding::kJpeg:
    case FrameEncoding::kPng: {
      std::vector<uchar> bytes;
      const bool jpeg = options.encoding == FrameEncoding::kJpeg;
      const std::vector<int> params = jpeg ? std::vector<int>{cv::IMWRITE_JPEG_QUALITY, options.jpeg_quality}
                                           : std::vector<int>{cv::IMWRITE_PNG_COMPRESSION, 1};
      if (!cv::imencode(jpeg ? ".jpg" : ".png", image, bytes, params))
        return absl::InternalError("image encoding failed");
      frame->mutable_encoded()->set_encoding(jpeg ? v1::IMAGE_ENCODING_JPEG : v1::IMAGE_ENCODING_PNG);
      frame->mutable_encoded()->set_data(bytes.data(), bytes.size());
      return absl::OkStatus();
    }
    case FrameEncoding::kRawGray:
    case FrameEncoding::kRawBgr: {
      const bool gray = options.encoding == FrameEncoding::kRawGray;
      cv::Mat converted;
      if (gray) {
        if (image.channels() == 3)
          cv::cvtColor(image, converted, cv::COLOR_BGR2GRAY);
        else
          converted = image;
      } else {
        if (image.channels() == 1)
          cv::cvtColor(image, converted, cv::COLOR_GRAY2BGR);
        else
          converted = image;
      }
      if (!converted.isContinuous()) converted = converted.clone();
      v1::RawImage* raw = frame->mutable_raw();
      raw->set_format(gray ? v1::PIXEL_FORMAT_GRAY8 : v1::PIXEL_FORMAT_BGR8);
      raw->set_width(converted.cols);
      raw->set_height(converted.rows);
      raw->set_stride(static_cast<uint32_t>(converted.step));
      raw->set_data(converted.data, converted.step * converted.rows);
      return absl::OkStatus();
    }
  }
  return absl::InternalError("unknown encoding");
}

}  // namespace marrt::client
