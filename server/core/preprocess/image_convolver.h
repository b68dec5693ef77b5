// Image Convolver (ICon, thesis 4.2.5 / 5.2.5): smoothing of a grey frame by two 1-D passes
// (horizontal, then vertical) instead of one 2-D mask, for the Gaussian and the box kernels, both
// separable. It denoises before the gradients (IGraC) and feeds the pyramid and the features.
// Complexity: t = k_ICon · W_ICon · P with W_ICon = s_x + s_y taps per pixel for the separable
// form (a 2-D mask would cost s_x · s_y).
#pragma once

#include <cstdint>

#include <opencv2/core.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace marrt {

enum class SmoothingKernel { kNone, kGaussian, kBox };

const char* SmoothingKernelName(SmoothingKernel kernel);

struct ConvolverOptions {
  SmoothingKernel kernel = SmoothingKernel::kGaussian;
  // Gaussian standard deviation, pixels; > 0 (Gaussian only).
  double gaussian_sigma = 1.0;
  // Taps per 1-D pass: odd, in [1, 63]; 0 = from sigma (2·ceil(3σ) + 1) for the Gaussian. The
  // box kernel needs an explicit size.
  int kernel_size = 0;
  absl::Status Check() const;
};

// The two 1-D kernels (CV_32F column vectors, each summing to 1) the options describe.
cv::Mat SmoothingKernel1D(const ConvolverOptions& options);

// Separable convolution of a CV_8UC1 or CV_32FC1 image, replicated borders; the output has the
// input's depth. InvalidField on bad options or image.
absl::StatusOr<cv::Mat> Smooth(const cv::Mat& image, const ConvolverOptions& options);

// Shorthands (options are CHECKed: they are for code with fixed parameters).
cv::Mat SeparableGaussian(const cv::Mat& image, double sigma, int kernel_size = 0);
cv::Mat SeparableBox(const cv::Mat& image, int kernel_size);

}  // namespace marrt
