#include "media/image_decoder.h"

#include <turbojpeg.h>

#include <cstring>
#include <memory>

#include <opencv2/imgcodecs.hpp>

#include "absl/strings/str_cat.h"
#include "server/core/util/field_error.h"
#include "server/core/util/status_macros.h"

namespace marrt {
namespace {

struct TjDeleter {
  void operator()(void* h) const { tjDestroy(h); }
};
using TjHandle = std::unique_ptr<void, TjDeleter>;

uint32_t ReadBigEndian32(const uint8_t* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | uint32_t{p[3]};
}

absl::StatusOr<ImageHeader> PeekJpeg(const uint8_t* data, size_t size, const std::string& field) {
  TjHandle tj(tjInitDecompress());
  if (!tj) return absl::InternalError("cannot start the JPEG decoder");
  int w = 0, h = 0, subsamp = 0, colorspace = 0;
  if (tjDecompressHeader3(tj.get(), data, static_cast<unsigned long>(size), &w, &h, &subsamp, &colorspace) != 0) {
    return InvalidField(field, absl::StrCat("not a JPEG image (", tjGetErrorStr2(tj.get()), ")"));
  }
  return ImageHeader{w, h};
}

absl::StatusOr<ImageHeader> PeekPng(const uint8_t* data, size_t size, const std::string& field) {
  static const uint8_t kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  // Signature (8) + IHDR length (4) + "IHDR" (4) + width (4) + height (4).
  if (size < 24 || std::memcmp(data, kSignature, 8) != 0 || std::memcmp(data + 12, "IHDR", 4) != 0) {
    return InvalidField(field, "not a PNG image (bad signature or IHDR)");
  }
  const uint32_t w = ReadBigEndian32(data + 16), h = ReadBigEndian32(data + 20);
  if (w == 0 || h == 0 || w > (1u << 30) || h > (1u << 30)) {
    return InvalidField(field, absl::StrCat("PNG header declares an invalid size ", w, "x", h));
  }
  return ImageHeader{static_cast<int>(w), static_cast<int>(h)};
}

absl::StatusOr<cv::Mat> DecodeJpeg(const uint8_t* data, size_t size, int width, int height, DecodeTarget target,
                                   const std::string& field) {
  TjHandle tj(tjInitDecompress());
  if (!tj) return absl::InternalError("cannot start the JPEG decoder");
  cv::Mat out(height, width, target == DecodeTarget::kGray ? CV_8UC1 : CV_8UC3);
  const int pixel_format = target == DecodeTarget::kGray ? TJPF_GRAY : TJPF_BGR;
  // Warnings (a truncated stream, corrupt entropy data) fail the frame too: a half-decoded
  // frame would feed the tracker invented pixels.
  if (tjDecompress2(tj.get(), data, static_cast<unsigned long>(size), out.data, width, static_cast<int>(out.step),
                    height, pixel_format, TJFLAG_STOPONWARNING) != 0) {
    return InvalidField(field, absl::StrCat("corrupt or truncated JPEG (", tjGetErrorStr2(tj.get()), ")"));
  }
  return out;
}

absl::StatusOr<cv::Mat> DecodePng(const uint8_t* data, size_t size, int width, int height, DecodeTarget target,
                                  const std::string& field) {
  cv::Mat out;
  try {
    const cv::Mat buf(1, static_cast<int>(size), CV_8UC1, const_cast<uint8_t*>(data));
    out = cv::imdecode(buf, target == DecodeTarget::kGray ? cv::IMREAD_GRAYSCALE : cv::IMREAD_COLOR);
  } catch (const cv::Exception& e) {
    return InvalidField(field, absl::StrCat("corrupt PNG (", e.what(), ")"));
  }
  if (out.empty() || out.cols != width || out.rows != height) {
    return InvalidField(field, "corrupt or truncated PNG");
  }
  if (out.depth() != CV_8U) out.convertTo(out, CV_8U, 1.0 / 257.0);
  return out;
}

}  // namespace

absl::StatusOr<ImageHeader> PeekImageHeader(ImageCodec codec, const uint8_t* data, size_t size,
                                            const std::string& field) {
  if (data == nullptr || size == 0) return InvalidField(field, "is empty");
  return codec == ImageCodec::kJpeg ? PeekJpeg(data, size, field) : PeekPng(data, size, field);
}

absl::StatusOr<cv::Mat> DecodeImage(ImageCodec codec, const uint8_t* data, size_t size, DecodeTarget target,
                                    const ImageLimits& limits, const std::string& field) {
  MARRT_ASSIGN_OR_RETURN(const ImageHeader header, PeekImageHeader(codec, data, size, field));
  if (header.width > limits.max_width || header.height > limits.max_height) {
    return InvalidField(field,
                        absl::StrCat("image ", header.width, "x", header.height, " exceeds the server's maximum ",
                                     limits.max_width, "x", limits.max_height));
  }
  return codec == ImageCodec::kJpeg ? DecodeJpeg(data, size, header.width, header.height, target, field)
                                    : DecodePng(data, size, header.width, header.height, target, field);
}

}  // namespace marrt
