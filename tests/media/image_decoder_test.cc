// Client-pushed JPEG/PNG frames: decoded exactly, and truncated or corrupt data is an error
// naming the field, never a half-grey frame.
#include "media/image_decoder.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "server/core/util/field_error.h"

namespace marrt {
namespace {

using ::testing::HasSubstr;

cv::Mat TestImage() {
  cv::Mat img(120, 160, CV_8UC3);
  cv::RNG(11).fill(img, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(img, img, cv::Size(5, 5), 1.5);
  return img;
}

std::vector<uchar> Encode(const std::string& ext, const cv::Mat& img) {
  std::vector<uchar> buf;
  EXPECT_TRUE(cv::imencode(ext, img, buf));
  return buf;
}

TEST(ImageDecoder, JpegDecodesToTheSameGreyAsOpenCv) {
  const auto jpeg = Encode(".jpg", TestImage());
  auto gray = DecodeImage(ImageCodec::kJpeg, jpeg.data(), jpeg.size(), DecodeTarget::kGray, {}, "frame.encoded.data");
  ASSERT_TRUE(gray.ok()) << gray.status();
  const cv::Mat reference = cv::imdecode(jpeg, cv::IMREAD_GRAYSCALE);
  EXPECT_EQ(gray->size(), reference.size());
  // libjpeg-turbo's direct-to-grey path and OpenCV's may round differently by one level.
  EXPECT_LE(cv::norm(*gray, reference, cv::NORM_INF), 1.0);
}

TEST(ImageDecoder, TruncatedJpegIsRejected) {
  auto jpeg = Encode(".jpg", TestImage());
  jpeg.resize(jpeg.size() / 2);
  auto gray = DecodeImage(ImageCodec::kJpeg, jpeg.data(), jpeg.size(), DecodeTarget::kGray, {}, "frame.encoded.data");
  ASSERT_FALSE(gray.ok());
  EXPECT_EQ(ErrorField(gray.status()), "frame.encoded.data");
  EXPECT_THAT(std::string(gray.status().message()), HasSubstr("truncated"));
}

TEST(ImageDecoder, CorruptJpegIsRejected) {
  auto jpeg = Encode(".jpg", TestImage());
  for (size_t i = jpeg.size() / 3; i < jpeg.size() / 3 + 64; ++i) jpeg[i] = 0xFF;
  auto gray = DecodeImage(ImageCodec::kJpeg, jpeg.data(), jpeg.size(), DecodeTarget::kGray, {}, "frame.encoded.data");
  EXPECT_FALSE(gray.ok());
}

TEST(ImageDecoder, PngRoundTripsAndTruncatedPngIsRejected) {
  const cv::Mat img = TestImage();
  auto png = Encode(".png", img);
  auto bgr = DecodeImage(ImageCodec::kPng, png.data(), png.size(), DecodeTarget::kBgr, {}, "frame.encoded.data");
  ASSERT_TRUE(bgr.ok()) << bgr.status();
  EXPECT_EQ(cv::norm(*bgr, img, cv::NORM_INF), 0.0);
  png.resize(png.size() * 2 / 3);
  auto cut = DecodeImage(ImageCodec::kPng, png.data(), png.size(), DecodeTarget::kGray, {}, "frame.encoded.data");
  EXPECT_FALSE(cut.ok());
}

TEST(ImageDecoder, OversizedHeaderIsRefusedBeforeDecoding) {
  const auto jpeg = Encode(".jpg", TestImage());
  ImageLimits limits;
  limits.max_width = 100;
  auto gray =
      DecodeImage(ImageCodec::kJpeg, jpeg.data(), jpeg.size(), DecodeTarget::kGray, limits, "frame.encoded.data");
  ASSERT_FALSE(gray.ok());
  EXPECT_THAT(std::string(gray.status().message()), HasSubstr("exceeds the server's maximum"));
}

TEST(ImageDecoder, GarbageIsNotAnImage) {
  const std::vector<uint8_t> junk(100, 0x42);
  EXPECT_FALSE(PeekImageHeader(ImageCodec::kJpeg, junk.data(), junk.size(), "f").ok());
  EXPECT_FALSE(PeekImageHeader(ImageCodec::kPng, junk.data(), junk.size(), "f").ok());
  EXPECT_FALSE(PeekImageHeader(ImageCodec::kPng, nullptr, 0, "f").ok());
}

}  // namespace
}  // namespace marrt
