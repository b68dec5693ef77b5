// ShaCal: the gradient energy, Nistér's measure, the variance of the Laplacian and the FFT
// high-frequency fraction all order a sharp rendered frame and its Gaussian-blurred copies
// (sigma 1, 2, 4) strictly; a flat image scores zero and a ramp its squared slope; the gradient
// energy from a frame's shared derivatives equals the stand-alone one exactly (and the timing of
// the decimator's measure, old and shared, is printed); options are checked by name.
#include "server/core/preprocess/sharpness.h"

#include <gtest/gtest.h>

#include "tests/core/median_timing.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <functional>
#include <vector>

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
    std::printf(
        "%-8s gradient energy %9.3f  nister %9.3f  laplacian variance %9.3f  fft high-frequency fraction %.6f "
        "(%lld us)\n",
        names[i], report->gradient_energy, report->nister, report->laplacian_variance, report->fft_high_frequency,
        static_cast<long long>(report->micros));
    reports.push_back(*report);
  }
  for (size_t i = 1; i < reports.size(); ++i) {
    EXPECT_LT(reports[i].gradient_energy, reports[i - 1].gradient_energy) << names[i];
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
  auto flat_report = MeasureSharpness(flat, SharpnessOptions{});
  ASSERT_TRUE(flat_report.ok());
  EXPECT_EQ(flat_report->gradient_energy, 0.0);
  // I = 2x + 3y: every interior Scharr derivative is 32 · (2, 3), so the energy is 2² + 3².
  cv::Mat ramp(24, 32, CV_8UC1);
  for (int y = 0; y < ramp.rows; ++y)
    for (int x = 0; x < ramp.cols; ++x) ramp.at<uchar>(y, x) = static_cast<uchar>(2 * x + 3 * y);
  auto ramp_report = MeasureSharpness(ramp, SharpnessOptions{});
  ASSERT_TRUE(ramp_report.ok());
  EXPECT_EQ(ramp_report->gradient_energy, 13.0);
  // Vertical stripes 0,10,0,10,...: every horizontal forward difference is ±10, vertical 0.
  cv::Mat stripes(16, 16, CV_8UC1);
  for (int x = 0; x < 16; ++x) stripes.col(x).setTo(x % 2 == 0 ? 0 : 10);
  EXPECT_DOUBLE_EQ(NisterSharpness(stripes), 100.0);
  EXPECT_GT(FftHighFrequencyFraction(stripes, 0.125), 0.9);  // all energy at 0.5 cycles/px
}

using testing_timing::MedianMicros;

TEST(SharpnessTest, SharedDerivativesGiveTheStandAloneGradientEnergy) {
  const std::vector<cv::Mat> frames =
      RenderGray(RenderRequest{.scenario = "orbit", .width = 640, .height = 480, .noise_sigma = 1.0}, 0, 1);
  ASSERT_EQ(frames.size(), 1u);
  const cv::Mat& gray = frames[0];
  // The pipeline's derivatives: the defaults, with the margin the Pre-processor keeps for KLT.
  FrameDerivativesOptions shared_options;
  shared_options.margin_px = 31;
  auto shared = ComputeFrameDerivatives(gray, shared_options);
  ASSERT_TRUE(shared.ok()) << shared.status();
  SharpnessOptions only_gradient_energy;
  only_gradient_energy.nister = only_gradient_energy.laplacian_variance = only_gradient_energy.fft_high_frequency =
      false;
  auto from_shared = MeasureSharpness(*shared, only_gradient_energy);
  auto stand_alone = MeasureSharpness(gray, only_gradient_energy);
  ASSERT_TRUE(from_shared.ok() && stand_alone.ok());
  EXPECT_GT(stand_alone->gradient_energy, 0.0);
  EXPECT_EQ(from_shared->gradient_energy, stand_alone->gradient_energy);
  EXPECT_EQ(GradientEnergy(*shared), stand_alone->gradient_energy);

  // What the decimator's measure costs a 640x480 frame: the old default (Nistér, from the grey
  // frame), the gradient energy stand-alone (its own derivative pass) and from the shared
  // derivatives (the pass paid once, in the Pre-processor's igrac stage).
  constexpr int kRepeats = 101;
  double sink = 0.0;
  const double nister_us = MedianMicros([&] { sink += NisterSharpness(gray); }, kRepeats);
  const double own_us =
      MedianMicros([&] { sink += MeasureSharpness(gray, only_gradient_energy)->gradient_energy; }, kRepeats);
  const double shared_us = MedianMicros([&] { sink += GradientEnergy(*shared); }, kRepeats);
  const double igrac_us =
      MedianMicros([&] { sink += ComputeFrameDerivatives(gray, shared_options)->gradient.sobel_aperture; }, kRepeats);
  std::printf(
      "decimator sharpness, 640x480, median of %d: old (Nister) %.1f us; gradient energy stand-alone %.1f us, "
      "from the shared derivatives %.1f us (the derivatives themselves, paid once per frame: %.1f us)\n",
      kRepeats, nister_us, own_us, shared_us, igrac_us);
  EXPECT_GT(sink, 0.0);
}

TEST(SharpnessTest, RejectsBadOptionsAndImages) {
  SharpnessOptions options;
  options.fft_cutoff_cycles_per_px = 0.5;
  EXPECT_EQ(ErrorField(options.Check()), "fft_cutoff_cycles_per_px");
  options = SharpnessOptions{};
  options.fft_max_side_px = 4;
  EXPECT_EQ(ErrorField(options.Check()), "fft_max_side_px");
  EXPECT_EQ(ErrorField(MeasureSharpness(cv::Mat(2, 2, CV_8UC1), SharpnessOptions{}).status()), "image");
  EXPECT_EQ(ErrorField(MeasureSharpness(FrameDerivatives{}, SharpnessOptions{}).status()), "image");
}

}  // namespace
}  // namespace marrt
