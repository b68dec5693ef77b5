// IFoCo: every raw layout converts to GRAY8 (and BGR8) exactly as OpenCV does, and a buffer that
// disagrees with its declared size is refused with the field named.
#include "media/pixel_format.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "server/core/util/field_error.h"

namespace marrt {
namespace {

using ::testing::HasSubstr;

cv::Mat TestBgr(int w, int h) {
  cv::Mat bgr(h, w, CV_8UC3);
  cv::RNG rng(7);
  rng.fill(bgr, cv::RNG::UNIFORM, 0, 256);
  return bgr;
}

RawImageView View(PixelFormat f, const cv::Mat& m, int stride = 0) {
  RawImageView v;
  v.format = f;
  v.width = m.cols;
  v.height = f == PixelFormat::kNv12 ? m.rows * 2 / 3 : m.rows;
  v.stride = stride;
  v.data = m.data;
  v.size = m.total() * m.elemSize();
  return v;
}

double MaxDiff(const cv::Mat& a, const cv::Mat& b) { return cv::norm(a, b, cv::NORM_INF); }

TEST(PixelFormat, Gray8RoundTripsAndHonoursStride) {
  cv::Mat gray;
  cv::cvtColor(TestBgr(64, 48), gray, cv::COLOR_BGR2GRAY);
  cv::Mat padded(48, 80, CV_8UC1, cv::Scalar(99));
  gray.copyTo(padded(cv::Rect(0, 0, 64, 48)));
  RawImageView v = View(PixelFormat::kGray8, padded, 80);
  v.width = 64;
  auto out = ConvertToGray(v, {}, "frame.raw");
  ASSERT_TRUE(out.ok()) << out.status();
  EXPECT_EQ(MaxDiff(*out, gray), 0.0);
}

TEST(PixelFormat, RgbBgrMatchOpenCv) {
  const cv::Mat bgr = TestBgr(64, 48);
  cv::Mat rgb, expected;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  cv::cvtColor(bgr, expected, cv::COLOR_BGR2GRAY);
  auto from_bgr = ConvertToGray(View(PixelFormat::kBgr8, bgr), {}, "frame.raw");
  auto from_rgb = ConvertToGray(View(PixelFormat::kRgb8, rgb), {}, "frame.raw");
  ASSERT_TRUE(from_bgr.ok() && from_rgb.ok());
  EXPECT_EQ(MaxDiff(*from_bgr, expected), 0.0);
  EXPECT_EQ(MaxDiff(*from_rgb, expected), 0.0);
  auto back = ConvertToBgr(View(PixelFormat::kRgb8, rgb), {}, "frame.raw");
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(MaxDiff(*back, bgr), 0.0);
}

TEST(PixelFormat, Nv12AndYuyvMatchOpenCv) {
  const cv::Mat bgr = TestBgr(64, 48);
  cv::Mat i420;
  cv::cvtColor(bgr, i420, cv::COLOR_BGR2YUV_I420);
  // I420 -> NV12: interleave the U and V planes.
  cv::Mat nv12 = i420.clone();
  const int y_size = 64 * 48, c_size = y_size / 4;
  for (int i = 0; i < c_size; ++i) {
    nv12.data[y_size + 2 * i] = i420.data[y_size + i];
    nv12.data[y_size + 2 * i + 1] = i420.data[y_size + c_size + i];
  }
  auto gray = ConvertToGray(View(PixelFormat::kNv12, nv12), {}, "frame.raw");
  ASSERT_TRUE(gray.ok()) << gray.status();
  EXPECT_EQ(MaxDiff(*gray, nv12.rowRange(0, 48)), 0.0);
  cv::Mat expected_bgr;
  cv::cvtColor(nv12, expected_bgr, cv::COLOR_YUV2BGR_NV12);
  auto bgr_out = ConvertToBgr(View(PixelFormat::kNv12, nv12), {}, "frame.raw");
  ASSERT_TRUE(bgr_out.ok());
  EXPECT_EQ(MaxDiff(*bgr_out, expected_bgr), 0.0);

  cv::Mat yuyv(48, 64, CV_8UC2);
  cv::RNG(3).fill(yuyv, cv::RNG::UNIFORM, 0, 256);
  cv::Mat expected_gray;
  cv::cvtColor(yuyv, expected_gray, cv::COLOR_YUV2GRAY_YUYV);
  auto yuyv_gray = ConvertToGray(View(PixelFormat::kYuyv, yuyv), {}, "frame.raw");
  ASSERT_TRUE(yuyv_gray.ok());
  EXPECT_EQ(MaxDiff(*yuyv_gray, expected_gray), 0.0);
}

TEST(PixelFormat, BayerMatchesOpenCv) {
  cv::Mat bayer(48, 64, CV_8UC1);
  cv::RNG(5).fill(bayer, cv::RNG::UNIFORM, 0, 256);
  cv::Mat expected;
  cv::cvtColor(bayer, expected, cv::COLOR_BayerBG2GRAY);  // OpenCV's name for an RGGB top-left
  auto out = ConvertToGray(View(PixelFormat::kBayerRggb8, bayer), {}, "frame.raw");
  ASSERT_TRUE(out.ok());
  EXPECT_EQ(MaxDiff(*out, expected), 0.0);
}

TEST(PixelFormat, ShortBufferIsRefusedNamingData) {
  cv::Mat gray(48, 64, CV_8UC1, cv::Scalar(1));
  RawImageView v = View(PixelFormat::kGray8, gray);
  v.size -= 10;
  const absl::Status st = ValidateRawImage(v, {}, "frame.raw");
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ErrorField(st), "frame.raw.data");
  EXPECT_THAT(std::string(st.message()), HasSubstr("truncated"));
}

TEST(PixelFormat, BadStrideAndSizesAreRefused) {
  cv::Mat gray(48, 64, CV_8UC1, cv::Scalar(1));
  RawImageView v = View(PixelFormat::kGray8, gray, 32);
  EXPECT_EQ(ErrorField(ValidateRawImage(v, {}, "frame.raw")), "frame.raw.stride");
  v = View(PixelFormat::kGray8, gray);
  v.width = 0;
  EXPECT_EQ(ErrorField(ValidateRawImage(v, {}, "frame.raw")), "frame.raw.width");
  ImageLimits small;
  small.max_width = 32;
  v = View(PixelFormat::kGray8, gray);
  EXPECT_EQ(ErrorField(ValidateRawImage(v, small, "frame.raw")), "frame.raw.width");
  cv::Mat odd(48, 63, CV_8UC1);
  EXPECT_EQ(ErrorField(ValidateRawImage(View(PixelFormat::kBayerGrbg8, odd), {}, "frame.raw")), "frame.raw.width");
}

}  // namespace
}  // namespace marrt
