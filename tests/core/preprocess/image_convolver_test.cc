// ICon: the separable Gaussian and box filters equal OpenCV's 2-D filters, keep the mean, and
// options are checked.
#include "server/core/preprocess/image_convolver.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "server/core/util/field_error.h"

namespace marrt {
namespace {

cv::Mat Noise(int w, int h) {
  cv::Mat m(h, w, CV_8UC1);
  cv::RNG rng(11);
  rng.fill(m, cv::RNG::UNIFORM, 0, 256);
  return m;
}

TEST(ImageConvolverTest, SeparableGaussianMatchesOpenCvGaussianBlur) {
  const cv::Mat img = Noise(64, 48);
  cv::Mat expected;
  cv::GaussianBlur(img, expected, cv::Size(7, 7), 1.0, 1.0, cv::BORDER_REPLICATE);
  EXPECT_LE(cv::norm(SeparableGaussian(img, 1.0), expected, cv::NORM_INF), 1.0);  // rounding only
  cv::Mat f;
  img.convertTo(f, CV_32F);
  cv::Mat expected_f;
  cv::GaussianBlur(f, expected_f, cv::Size(7, 7), 1.0, 1.0, cv::BORDER_REPLICATE);
  EXPECT_LE(cv::norm(SeparableGaussian(f, 1.0), expected_f, cv::NORM_INF), 1e-3);
}

TEST(ImageConvolverTest, SeparableBoxMatchesOpenCvBlur) {
  cv::Mat f;
  Noise(64, 48).convertTo(f, CV_32F);
  cv::Mat expected;
  cv::blur(f, expected, cv::Size(5, 5), cv::Point(-1, -1), cv::BORDER_REPLICATE);
  EXPECT_LE(cv::norm(SeparableBox(f, 5), expected, cv::NORM_INF), 1e-3);
}

TEST(ImageConvolverTest, KernelsSumToOne) {
  ConvolverOptions options;
  options.gaussian_sigma = 2.0;
  const cv::Mat g = SmoothingKernel1D(options);
  EXPECT_EQ(g.rows, 13);
  EXPECT_NEAR(cv::sum(g)[0], 1.0, 1e-6);
  options.kernel = SmoothingKernel::kBox;
  options.kernel_size = 9;
  EXPECT_NEAR(cv::sum(SmoothingKernel1D(options))[0], 1.0, 1e-6);
}

TEST(ImageConvolverTest, RejectsBadOptionsAndImages) {
  ConvolverOptions options;
  options.gaussian_sigma = 0.0;
  EXPECT_EQ(ErrorField(options.Check()), "gaussian_sigma");
  options = ConvolverOptions{};
  options.kernel_size = 4;
  EXPECT_EQ(ErrorField(options.Check()), "kernel_size");
  options = ConvolverOptions{};
  options.kernel = SmoothingKernel::kBox;
  EXPECT_EQ(ErrorField(options.Check()), "kernel_size");
  EXPECT_EQ(ErrorField(Smooth(cv::Mat(4, 4, CV_8UC3), ConvolverOptions{}).status()), "image");
}

}  // namespace
}  // namespace marrt
