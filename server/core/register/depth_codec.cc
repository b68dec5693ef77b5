#include "server/core/register/depth_codec.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "absl/strings/str_format.h"
#include "server/core/util/field_error.h"

namespace marrt {

absl::StatusOr<std::string> EncodeDepth(const cv::Mat& depth, DepthEncoding encoding) {
  if (depth.empty() || depth.type() != CV_32F) return InvalidField("depth", "must be a CV_32F image");
  if (encoding == DepthEncoding::kFloat32) {
    std::string out(depth.total() * sizeof(float), '\0');
    char* dst = out.data();
    for (int y = 0; y < depth.rows; ++y) {
      const float* row = depth.ptr<float>(y);
      for (int x = 0; x < depth.cols; ++x) {
        const float v = row[x] > 0.0f ? row[x] : std::numeric_limits<float>::quiet_NaN();
        std::memcpy(dst, &v, sizeof(float));  // the hosts we build for are little-endian
        dst += sizeof(float);
      }
    }
    return out;
  }
  cv::Mat mm(depth.size(), CV_16U);
  for (int y = 0; y < depth.rows; ++y) {
    const float* row = depth.ptr<float>(y);
    uint16_t* out = mm.ptr<uint16_t>(y);
    for (int x = 0; x < depth.cols; ++x) {
      const double v = row[x] > 0.0f ? std::round(1000.0 * row[x]) : 0.0;
      out[x] = static_cast<uint16_t>(std::min(v, 65535.0));
    }
  }
  std::vector<uint8_t> png;
  // Fast zlib level: depth maps change every frame.
  if (!cv::imencode(".png", mm, png,
                    {cv::IMWRITE_PNG_COMPRESSION, 1, cv::IMWRITE_PNG_STRATEGY, cv::IMWRITE_PNG_STRATEGY_RLE})) {
    return absl::InternalError("PNG encoding of the depth map failed");
  }
  return std::string(png.begin(), png.end());
}

absl::StatusOr<cv::Mat> DecodeDepth(const std::string& data, DepthEncoding encoding, int width, int height) {
  if (encoding == DepthEncoding::kFloat32) {
    if (data.size() != static_cast<size_t>(width) * height * sizeof(float)) {
      return InvalidField("depth.data", absl::StrFormat("holds %zu bytes, %dx%d float32 needs %zu", data.size(), width,
                                                        height, static_cast<size_t>(width) * height * sizeof(float)));
    }
    cv::Mat depth(height, width, CV_32F);
    std::memcpy(depth.data, data.data(), data.size());
    cv::patchNaNs(depth, 0.0);
    return depth;
  }
  const cv::Mat raw(1, static_cast<int>(data.size()), CV_8U, const_cast<char*>(data.data()));
  const cv::Mat mm = cv::imdecode(raw, cv::IMREAD_UNCHANGED);
  if (mm.empty() || mm.type() != CV_16U || mm.cols != width || mm.rows != height) {
    return InvalidField("depth.data", absl::StrFormat("is not a %dx%d 16-bit PNG", width, height));
  }
  cv::Mat depth;
  mm.convertTo(depth, CV_32F, 1e-3);
  return depth;
}

}  // namespace marrt
