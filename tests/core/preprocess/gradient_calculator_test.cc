// IGraC: Sobel and Scharr gradients equal OpenCV's, recover the slope of a ramp once scaled, and
// FrameDerivatives (the per-frame form the pipeline shares) holds exactly cv::Sobel's or
// cv::Scharr's derivatives of the smoothed frame, interleaved, inside a zero margin, for any frame
// size down to 1x1; options are checked by name.
#include "server/core/preprocess/gradient_calculator.h"

#include <gtest/gtest.h>

#include <utility>
#include <vector>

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

// The channels of `dxdy` as CV_16S planes.
std::pair<cv::Mat, cv::Mat> Planes(const cv::Mat& dxdy) {
  std::vector<cv::Mat> planes;
  cv::split(dxdy, planes);
  return {planes[0], planes[1]};
}

TEST(GradientCalculatorTest, FrameDerivativesSmoothThenDifferentiate) {
  cv::Mat ramp;
  Ramp(40, 30).convertTo(ramp, CV_8U);  // 2x + 3y <= 165: exact in 8 bits
  FrameDerivativesOptions options;
  options.smoothing.kernel = SmoothingKernel::kGaussian;
  options.smoothing.gaussian_sigma = 1.0;
  options.gradient.op = GradientOperator::kSobel;
  auto d = ComputeFrameDerivatives(ramp, options);
  ASSERT_TRUE(d.ok()) << d.status();
  ASSERT_EQ(d->smoothed.size(), ramp.size());
  ASSERT_EQ(d->dxdy.type(), CV_16SC2);
  const cv::Rect interior(6, 6, 28, 18);
  // Smoothing keeps a ramp a ramp away from the borders (up to the 8-bit rounding).
  EXPECT_LE(cv::norm(d->smoothed(interior), ramp(interior), cv::NORM_INF), 1.0);
  const auto [dx, dy] = Planes(d->dxdy);
  cv::Mat slope_x, slope_y;
  dx(interior).convertTo(slope_x, CV_32F, 1.0 / GradientScale(options.gradient));
  dy(interior).convertTo(slope_y, CV_32F, 1.0 / GradientScale(options.gradient));
  EXPECT_LE(cv::norm(slope_x - 2.0, cv::NORM_INF), 0.5);
  EXPECT_LE(cv::norm(slope_y - 3.0, cv::NORM_INF), 0.5);
}

TEST(GradientCalculatorTest, FrameDerivativesEqualOpenCvsOperatorsWithReflectedBorders) {
  cv::RNG rng(11);
  for (const cv::Size size :
       {cv::Size(64, 48), cv::Size(33, 17), cv::Size(3, 2), cv::Size(1, 5), cv::Size(7, 1), cv::Size(1, 1)}) {
    cv::Mat img(size, CV_8UC1);
    rng.fill(img, cv::RNG::UNIFORM, 0, 256);
    for (GradientOperator op : {GradientOperator::kSobel, GradientOperator::kScharr}) {
      FrameDerivativesOptions options;
      options.gradient.op = op;
      options.margin_px = 4;
      auto d = ComputeFrameDerivatives(img, options);
      ASSERT_TRUE(d.ok()) << d.status();
      EXPECT_TRUE(d->Of(img));
      EXPECT_EQ(d->smoothed.data, img.data) << "no smoothing: the frame itself, not a copy";
      cv::Mat ex, ey;
      if (op == GradientOperator::kScharr) {
        cv::Scharr(img, ex, CV_16S, 1, 0, 1.0, 0.0, cv::BORDER_REFLECT_101);
        cv::Scharr(img, ey, CV_16S, 0, 1, 1.0, 0.0, cv::BORDER_REFLECT_101);
      } else {
        cv::Sobel(img, ex, CV_16S, 1, 0, 3, 1.0, 0.0, cv::BORDER_REFLECT_101);
        cv::Sobel(img, ey, CV_16S, 0, 1, 3, 1.0, 0.0, cv::BORDER_REFLECT_101);
      }
      const auto [dx, dy] = Planes(d->dxdy);
      EXPECT_EQ(cv::norm(dx, ex, cv::NORM_INF), 0.0) << GradientOperatorName(op) << " " << size;
      EXPECT_EQ(cv::norm(dy, ey, cv::NORM_INF), 0.0) << GradientOperatorName(op) << " " << size;
      // The margin around the derivatives is zero, all of it.
      cv::Size whole;
      cv::Point offset;
      d->dxdy.locateROI(whole, offset);
      EXPECT_EQ(offset, cv::Point(4, 4));
      EXPECT_EQ(whole, cv::Size(size.width + 8, size.height + 8));
      cv::Mat buffer = d->dxdy;
      buffer.adjustROI(4, 4, 4, 4);
      cv::Mat margin = buffer.clone();
      margin(cv::Rect(4, 4, size.width, size.height)).setTo(cv::Scalar::all(1));
      EXPECT_EQ(cv::norm(margin.reshape(1), cv::NORM_L1), 2.0 * size.area()) << "non-zero margin, " << size;
    }
  }
}

TEST(GradientCalculatorTest, RejectsBadOptionsByName) {
  GradientOptions gradient;
  gradient.sobel_aperture = 4;
  EXPECT_EQ(ErrorField(gradient.Check()), "sobel_aperture");
  FrameDerivativesOptions options;
  options.smoothing.kernel = SmoothingKernel::kGaussian;
  options.smoothing.gaussian_sigma = -1.0;
  EXPECT_EQ(ErrorField(options.Check()), "smoothing.gaussian_sigma");
  options = FrameDerivativesOptions{};
  options.gradient.sobel_aperture = 2;
  EXPECT_EQ(ErrorField(options.Check()), "gradient.sobel_aperture");
  options = FrameDerivativesOptions{};
  options.gradient.op = GradientOperator::kSobel;
  options.gradient.sobel_aperture = 5;
  EXPECT_EQ(ErrorField(options.Check()), "gradient.sobel_aperture");
  options = FrameDerivativesOptions{};
  options.margin_px = -1;
  EXPECT_EQ(ErrorField(options.Check()), "margin_px");
  EXPECT_EQ(ErrorField(ComputeGradients(cv::Mat(), GradientOptions{}).status()), "image");
  EXPECT_EQ(ErrorField(ComputeFrameDerivatives(cv::Mat(4, 4, CV_32F), FrameDerivativesOptions{}).status()), "image");
}

}  // namespace
}  // namespace marrt
