// A marrt.v1 Frame -> pixels: pixel formats and codecs from the wire, the cheap pre-queue checks
// and the decode on the worker (see the header).
#include "server/service/frame_proto.h"

#include <cmath>

#include <algorithm>
#include <string>

#include "absl/strings/str_cat.h"
#include "server/core/util/field_error.h"
#include "server/core/util/status_macros.h"

namespace marrt {

namespace {

absl::StatusOr<PixelFormat> PixelFormatFromProto(v1::PixelFormat f) {
  switch (f) {
    case v1::PIXEL_FORMAT_GRAY8: return PixelFormat::kGray8;
    case v1::PIXEL_FORMAT_RGB8: return PixelFormat::kRgb8;
    case v1::PIXEL_FORMAT_BGR8: return PixelFormat::kBgr8;
    case v1::PIXEL_FORMAT_NV12: return PixelFormat::kNv12;
    case v1::PIXEL_FORMAT_YUYV: return PixelFormat::kYuyv;
    case v1::PIXEL_FORMAT_BAYER_RGGB8: return PixelFormat::kBayerRggb8;
    case v1::PIXEL_FORMAT_BAYER_BGGR8: return PixelFormat::kBayerBggr8;
    case v1::PIXEL_FORMAT_BAYER_GRBG8: return PixelFormat::kBayerGrbg8;
    case v1::PIXEL_FORMAT_BAYER_GBRG8: return PixelFormat::kBayerGbrg8;
    default: return InvalidField("frame.raw.format", absl::StrCat("unknown pixel format ", static_cast<int>(f)));
  }
}

absl::StatusOr<RawImageView> RawView(const v1::RawImage& raw) {
  RawImageView view;
  MARRT_ASSIGN_OR_RETURN(view.format, PixelFormatFromProto(raw.format()));
  view.width = static_cast<int>(std::min<uint32_t>(raw.width(), 1u << 30));
  view.height = static_cast<int>(std::min<uint32_t>(raw.height(), 1u << 30));
  view.stride = static_cast<int>(std::min<uint32_t>(raw.stride(), 1u << 30));
  view.data = reinterpret_cast<const uint8_t*>(raw.data().data());
  view.size = raw.data().size();
  return view;
}

absl::StatusOr<ImageCodec> CodecFromProto(v1::ImageEncoding e) {
  switch (e) {
    case v1::IMAGE_ENCODING_JPEG: return ImageCodec::kJpeg;
    case v1::IMAGE_ENCODING_PNG: return ImageCodec::kPng;
    default: return InvalidField("frame.encoded.encoding", "must be JPEG or PNG");
  }
}

absl::Status CheckSize(int width, int height, const CameraIntrinsics& camera, const std::string& field) {
  if (width != camera.width || height != camera.height) {
    return InvalidField(field, absl::StrCat("image is ", width, "x", height, " but the session's camera is ",
                                            camera.width, "x", camera.height));
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status ValidateFrame(const v1::Frame& frame, const CameraIntrinsics& camera, const OpenLimits& limits) {
  if (!std::isfinite(frame.timestamp_s())) return InvalidField("frame.timestamp_s", "is not finite");
  const bool encoded = frame.image_case() == v1::Frame::kEncoded;
  const size_t bytes = encoded ? frame.encoded().data().size() : frame.raw().data().size();
  if (static_cast<int64_t>(bytes) > limits.max_frame_bytes) {
    return FieldError(
        absl::StatusCode::kResourceExhausted, encoded ? "frame.encoded.data" : "frame.raw.data",
        absl::StrCat(bytes, " bytes, above the server's limit of ", limits.max_frame_bytes, " bytes (--max-frame-mb)"));
  }
  switch (frame.image_case()) {
    case v1::Frame::kEncoded: {
      MARRT_ASSIGN_OR_RETURN(const ImageCodec codec, CodecFromProto(frame.encoded().encoding()));
      const std::string& data = frame.encoded().data();
      MARRT_ASSIGN_OR_RETURN(
          const ImageHeader header,
          PeekImageHeader(codec, reinterpret_cast<const uint8_t*>(data.data()), data.size(), "frame.encoded.data"));
      return CheckSize(header.width, header.height, camera, "frame.encoded.data");
    }
    case v1::Frame::kRaw: {
      MARRT_ASSIGN_OR_RETURN(const RawImageView view, RawView(frame.raw()));
      MARRT_RETURN_IF_ERROR(CheckSize(view.width, view.height, camera, "frame.raw.width"));
      return ValidateRawImage(view, limits.image, "frame.raw");
    }
    default: return InvalidField("frame.image", "holds neither `encoded` nor `raw` pixels");
  }
}

absl::StatusOr<cv::Mat> FrameToImage(const v1::Frame& frame, const ImageLimits& limits, DecodeTarget target) {
  if (frame.image_case() == v1::Frame::kEncoded) {
    MARRT_ASSIGN_OR_RETURN(const ImageCodec codec, CodecFromProto(frame.encoded().encoding()));
    const std::string& data = frame.encoded().data();
    return DecodeImage(codec, reinterpret_cast<const uint8_t*>(data.data()), data.size(), target, limits,
                       "frame.encoded.data");
  }
  if (frame.image_case() == v1::Frame::kRaw) {
    MARRT_ASSIGN_OR_RETURN(const RawImageView view, RawView(frame.raw()));
    return target == DecodeTarget::kGray ? ConvertToGray(view, limits, "frame.raw")
                                         : ConvertToBgr(view, limits, "frame.raw");
  }
  return InvalidField("frame.image", "holds neither `encoded` nor `raw` pixels");
}

}  // namespace marrt
