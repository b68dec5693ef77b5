#include "server/core/preprocess/image_convolver.h"

#include <cmath>

#include <glog/logging.h>
#include <opencv2/imgproc.hpp>

#include "server/core/preprocess/input_checks.h"
#include "server/core/util/field_error.h"

namespace marrt {

const char* SmoothingKernelName(SmoothingKernel kernel) {
  switch (kernel) {
    case SmoothingKernel::kNone: return "none";
    case SmoothingKernel::kGaussian: return "gaussian";
    case SmoothingKernel::kBox: return "box";
  }
  return "unknown";
}

absl::Status ConvolverOptions::Check() const {
  if (kernel == SmoothingKernel::kGaussian && !(gaussian_sigma > 0.0 && gaussian_sigma <= 10.0)) {
    return InvalidField("gaussian_sigma", "must be in (0, 10]");
  }
  if (kernel_size != 0 && (kernel_size < 1 || kernel_size > 63 || kernel_size % 2 == 0)) {
    return InvalidField("kernel_size", "must be 0 (from sigma) or odd in [1, 63]");
  }
  if (kernel == SmoothingKernel::kBox && kernel_size == 0) {
    return InvalidField("kernel_size", "the box kernel needs an explicit odd size");
  }
  return absl::OkStatus();
}

cv::Mat SmoothingKernel1D(const ConvolverOptions& options) {
  switch (options.kernel) {
    case SmoothingKernel::kNone: return cv::Mat::ones(1, 1, CV_32F);
    case SmoothingKernel::kGaussian: {
      const int size = options.kernel_size > 0 ? options.kernel_size
                                               : 2 * static_cast<int>(std::ceil(3.0 * options.gaussian_sigma)) + 1;
      return cv::getGaussianKernel(size, options.gaussian_sigma, CV_32F);
    }
    case SmoothingKernel::kBox: return cv::Mat(options.kernel_size, 1, CV_32F, cv::Scalar(1.0 / options.kernel_size));
  }
  return cv::Mat::ones(1, 1, CV_32F);
}

absl::StatusOr<cv::Mat> Smooth(const cv::Mat& image, const ConvolverOptions& options) {
  if (absl::Status s = options.Check(); !s.ok()) return s;
  if (absl::Status s = RequireGray8Or32F(image, "image"); !s.ok()) return s;
  if (options.kernel == SmoothingKernel::kNone) return image.clone();
  const cv::Mat k = SmoothingKernel1D(options);
  cv::Mat out;
  cv::sepFilter2D(image, out, image.depth(), k, k, cv::Point(-1, -1), 0.0, cv::BORDER_REPLICATE);
  return out;
}

cv::Mat SeparableGaussian(const cv::Mat& image, double sigma, int kernel_size) {
  ConvolverOptions options;
  options.kernel = SmoothingKernel::kGaussian;
  options.gaussian_sigma = sigma;
  options.kernel_size = kernel_size;
  absl::StatusOr<cv::Mat> out = Smooth(image, options);
  CHECK(out.ok()) << out.status();
  return *std::move(out);
}

cv::Mat SeparableBox(const cv::Mat& image, int kernel_size) {
  ConvolverOptions options;
  options.kernel = SmoothingKernel::kBox;
  options.kernel_size = kernel_size;
  absl::StatusOr<cv::Mat> out = Smooth(image, options);
  CHECK(out.ok()) << out.status();
  return *std::move(out);
}

}  // namespace marrt
