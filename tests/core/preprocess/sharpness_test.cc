// ShaCal: Nistér's measure, the variance of the Laplacian and the FFT high-frequency fraction all
// order a sharp rendered frame and its Gaussian-blurred copies (sigma 1, 2, 4) strictly; a flat
// image scores zero; options are checked by name.
#include "server/core/preprocess/sharpness.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "server/core/util/field_error.h"
#include "tests/core/preprocess/rendered_frames.h"

namespace marrt {
namespace {

using preprocess_test::RenderGray;
using preprocess_test::RenderRequest;

TEST(SharpnessTest, AllMeasuresOrderIncreasinglyBlurredCopies) {
  const std::vector<cv::Mat> frames = RenderGray(RenderRequest{}, 0, 1);
  ASSERT_EQ(frames.size(), 1u);
  std::vector<cv::Mat> images{frames[0]};
  for (double sigma : {1.0, 2.0, 4.0}) {
    cv::Mat blurred;
    cv::GaussianBlur(frames[0], blurred, cv::Size(0, 0), sigma, sigma, cv::BORDER_REPLICATE);
    images.push_back(blurred);
  }
  const char* names[] = {"sharp", "sigma 1", "sigma 2", "sigma 4"};
  std::vector<SharpnessReport> reports;
  for (size_t i = 0; i < images.size(); ++i) {
    auto report = MeasureSharpness(images[i], SharpnessOptions{});
    ASSERT_TRUE(report.ok()) << report.status();
    std::printf("%-8s nister %9.3f  laplacian variance %9.3f  fft high-frequency fraction %.6f  (%lld us)\n", names[i],
                report->nister, report->laplacian_variance, report->fft_high_frequency,
                static_cast<long long>(report->micros));
    reports.push_back(*report);
  }
  for (size_t i = 1; i < reports.size(); ++i) {
    EXPECT_LT(reports[i].nister, reports[i - 1].nister) << names[i];
    EXPECT_LT(reports[i].laplacian_variance, reports[i - 1].laplacian_variance) << names[i];
    EXPECT_LT(reports[i].fft_high_frequency, reports[i - 1].fft_high_frequency) << names[i];
  }
}

TEST(SharpnessTest, ShrunkFftKeepsTheOrder) {
  const std::vector<cv::Mat> frames = RenderGray(RenderRequest{}, 0, 1);
  ASSERT_EQ(frames.size(), 1u);
  SharpnessOptions options;
  options.fft_max_side_px = 160;  // half size: the 1/8 cutoff becomes 1/4 on the thumbnail
  cv::Mat blurred;
  cv::GaussianBlur(frames[0], blurred, cv::Size(0, 0), 2.0);
  auto sharp = MeasureSharpness(frames[0], options);
  auto blur = MeasureSharpness(blurred, options);
  ASSERT_TRUE(sharp.ok() && blur.ok());
  EXPECT_LT(blur->fft_high_frequency, sharp->fft_high_frequency);
}

TEST(SharpnessTest, FlatImageScoresZeroAndKnownPatternScoresExactly) {
  const cv::Mat flat(32, 32, CV_8UC1, cv::Scalar(77));
  EXPECT_EQ(NisterSharpness(flat), 0.0);
  EXPECT_EQ(LaplacianVariance(flat), 0.0);
  EXPECT_EQ(FftHighFrequencyFraction(flat, 0.125), 0.0);
  // Vertical stripes 0,10,0,10,...: every horizontal forward difference is ±10, vertical 0.
  cv::Mat stripes(16, 16, CV_8UC1);
  for (int x = 0; x < 16; ++x) stripes.col(x).setTo(x % 2 == 0 ? 0 : 10);
  EXPECT_DOUBLE_EQ(NisterSharpness(stripes), 100.0);
  EXPECT_GT(FftHighFrequencyFraction(stripes, 0.125), 0.9);  // all energy at 0.5 cycles/px
}

TEST(SharpnessTest, RejectsBadOptionsAndImages) {
  SharpnessOptions options;
  options.fft_cutoff_cycles_per_px = 0.5;
  EXPECT_EQ(ErrorField(options.Check()), "fft_cutoff_cycles_per_px");
  options = SharpnessOptions{};
  options.fft_max_side_px = 4;
  EXPECT_EQ(ErrorField(options.Check()), "fft_max_side_px");
  EXPECT_EQ(ErrorField(MeasureSharpness(cv::Mat(2, 2, CV_8UC1), SharpnessOptions{}).status()), "image");
}

}  // namespace
}  // namespace marrt
