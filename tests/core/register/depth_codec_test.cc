// Depth maps on the wire: PNG16 in thousandths of a unit and raw float32 round-trip, unknown
// stays unknown, far depths clamp, and a bad payload names the field.
#include "server/core/register/depth_codec.h"

#include <cmath>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include "server/core/util/field_error.h"
#include "server/core/util/timing.h"

namespace marrt {
namespace {

cv::Mat RandomDepth(int width, int height) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> z(0.3f, 20.0f);
  cv::Mat depth(height, width, CV_32F);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) depth.at<float>(y, x) = (x + y) % 7 == 0 ? 0.0f : z(rng);
  }
  return depth;
}

TEST(DepthCodecTest, Png16RoundTripsToAMillimetre) {
  const cv::Mat depth = RandomDepth(320, 240);
  EncodeDepth(depth, DepthEncoding::kPng16Mm).IgnoreError();  // the first call sets up libpng
  const Stopwatch watch;
  auto png = EncodeDepth(depth, DepthEncoding::kPng16Mm);
  std::printf("PNG16 encode of 320x240: %.2f ms, %zu bytes\n", watch.ElapsedSeconds() * 1e3, png->size());
  ASSERT_TRUE(png.ok()) << png.status();
  auto back = DecodeDepth(*png, DepthEncoding::kPng16Mm, 320, 240);
  ASSERT_TRUE(back.ok()) << back.status();
  for (int y = 0; y < 240; ++y) {
    for (int x = 0; x < 320; ++x) {
      const float z = depth.at<float>(y, x), b = back->at<float>(y, x);
      if (z == 0.0f) {
        EXPECT_EQ(b, 0.0f);
      } else {
        EXPECT_NEAR(b, z, 0.0005f + 1e-5f);  // half a millimetre, plus float rounding
      }
    }
  }
}

TEST(DepthCodecTest, Float32KeepsEveryBitAndUnknownIsNaN) {
  const cv::Mat depth = RandomDepth(64, 48);
  auto raw = EncodeDepth(depth, DepthEncoding::kFloat32);
  ASSERT_TRUE(raw.ok());
  ASSERT_EQ(raw->size(), 64u * 48u * 4u);
  float first;
  std::memcpy(&first, raw->data(), 4);
  EXPECT_TRUE(std::isnan(first)) << "pixel (0, 0) is unknown";
  auto back = DecodeDepth(*raw, DepthEncoding::kFloat32, 64, 48);
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(cv::norm(*back, depth, cv::NORM_INF), 0.0);
}

TEST(DepthCodecTest, FarDepthsClampAndBadPayloadsNameTheField) {
  cv::Mat depth(2, 2, CV_32F, cv::Scalar(100.0f));
  auto png = EncodeDepth(depth, DepthEncoding::kPng16Mm);
  ASSERT_TRUE(png.ok());
  EXPECT_FLOAT_EQ(DecodeDepth(*png, DepthEncoding::kPng16Mm, 2, 2)->at<float>(0, 0), 65.535f);
  EXPECT_EQ(ErrorField(DecodeDepth("xx", DepthEncoding::kFloat32, 2, 2).status()), "depth.data");
  EXPECT_EQ(ErrorField(DecodeDepth("not a png", DepthEncoding::kPng16Mm, 2, 2).status()), "depth.data");
  EXPECT_EQ(ErrorField(EncodeDepth(cv::Mat(2, 2, CV_8U), DepthEncoding::kFloat32).status()), "depth");
}

}  // namespace
}  // namespace marrt
