// IGraC: Sobel and Scharr gradients equal OpenCV's, recover the slope of a ramp once scaled, and
// FrameDerivatives shares one smoothing + gradient pass; options are checked by name.
#include "server/core/preprocess/gradient_calculator.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "server/core/util/field_error.h"

namespace marrt {
namespace {

// I(x, y) = 2x + 3y (float, no rounding).
cv::Mat Ramp(int w, int h) {
  cv::Mat m(h, w, CV_32F);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) m.at<float>(y, x) = static_cast<float>(2 * x + 3 * y);
  return m;
}

TEST(GradientCalculatorTest, OperatorsRecoverRampSlopeInTheInterior) {
  const cv::Mat ramp = Ramp(32, 24);
  const cv::Rect interior(4, 4, 24, 16);
  for (GradientOperator op : {GradientOperator::kSobel, GradientOperator::kScharr}) {
    GradientOptions options;
    options.op = op;
    auto g = ComputeGradients(ramp, options);
    ASSERT_TRUE(g.ok()) << g.status();
    const double s = GradientScale(options);
    cv::Mat dx = g->dx(interior) / s, dy = g->dy(interior) / s;
    EXPECT_LE(cv::norm(dx - 2.0, cv::NORM_INF), 1e-4) << GradientOperatorName(op);
    EXPECT_LE(cv::norm(dy - 3.0, cv::NORM_INF), 1e-4) << GradientOperatorName(op);
  }
}

TEST(GradientCalculatorTest, MatchesOpenCvOnAnImage) {
  cv::Mat img(48, 64, CV_8UC1);
  cv::RNG rng(5);
  rng.fill(img, cv::RNG::UNIFORM, 0, 256);
  GradientOptions options;
  options.op = GradientOperator::kScharr;
  auto g = ComputeGradients(img, options);
  ASSERT_TRUE(g.ok());
  cv::Mat expected;
  cv::Scharr(img, expected, CV_32F, 1, 0, 1.0, 0.0, cv::BORDER_REPLICATE);
  EXPECT_EQ(cv::norm(g->dx, expected, cv::NORM_INF), 0.0);
}

TEST(GradientCalculatorTest, FrameDerivativesSmoothThenDifferentiate) {
  const cv::Mat ramp = Ramp(40, 30);
  FrameDerivativesOptions options;  // Gaussian sigma 1, Sobel 3x3
  auto d = ComputeFrameDerivatives(ramp, options);
  ASSERT_TRUE(d.ok()) << d.status();
  EXPECT_EQ(d->smoothed.size(), ramp.size());
  const cv::Rect interior(6, 6, 28, 18);
  // Smoothing keeps a ramp a ramp away from the borders.
  EXPECT_LE(cv::norm(d->smoothed(interior) - ramp(interior), cv::NORM_INF), 1e-3);
  cv::Mat dx = d->gradients.dx(interior) / GradientScale(options.gradient);
  EXPECT_LE(cv::norm(dx - 2.0, cv::NORM_INF), 1e-3);
  EXPECT_GT(d->MeanSquaredGradient(GradientScale(options.gradient)), 10.0);  // ~2² + 3², less at borders
}

TEST(GradientCalculatorTest, RejectsBadOptionsByName) {
  GradientOptions gradient;
  gradient.sobel_aperture = 4;
  EXPECT_EQ(ErrorField(gradient.Check()), "sobel_aperture");
  FrameDerivativesOptions options;
  options.smoothing.gaussian_sigma = -1.0;
  EXPECT_EQ(ErrorField(options.Check()), "smoothing.gaussian_sigma");
  options = FrameDerivativesOptions{};
  options.gradient.sobel_aperture = 2;
  EXPECT_EQ(ErrorField(options.Check()), "gradient.sobel_aperture");
  EXPECT_EQ(ErrorField(ComputeGradients(cv::Mat(), GradientOptions{}).status()), "image");
}

}  // namespace
}  // namespace marrt
