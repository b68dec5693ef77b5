#include "server/core/preprocess/gradient_calculator.h"

#include <opencv2/imgproc.hpp>

#include "server/core/preprocess/input_checks.h"
#include "server/core/util/field_error.h"
#include "server/core/util/timing.h"

namespace marrt {
const char* GradientOperatorName(GradientOperator op) {
  switch (op) {
    case GradientOperator::kSobel: return "sobel";
    case GradientOperator::kScharr: return "scharr";
  }
  return "unknown";
}

absl::Status GradientOptions::Check() const {
  if (sobel_aperture != 1 && sobel_aperture != 3 && sobel_aperture != 5 && sobel_aperture != 7) {
    return InvalidField("sobel_aperture", "must be 1, 3, 5 or 7");
  }
  return absl::OkStatus();
}

double GradientScale(const GradientOptions& options) {
  if (options.op == GradientOperator::kScharr) return 32.0;
  switch (options.sobel_aperture) {
    case 1: return 2.0;  // [-1 0 1], no smoothing
    case 3: return 8.0;
    case 5: return 128.0;
    default: return 2048.0;
  }
}

absl::StatusOr<ImageGradients> ComputeGradients(const cv::Mat& image, const GradientOptions& options) {
  if (absl::Status s = options.Check(); !s.ok()) return s;
  if (absl::Status s = RequireGray8Or32F(image, "image"); !s.ok()) return s;
  ImageGradients g;
  if (options.op == GradientOperator::kScharr) {
    cv::Scharr(image, g.dx, CV_32F, 1, 0, 1.0, 0.0, cv::BORDER_REPLICATE);
    cv::Scharr(image, g.dy, CV_32F, 0, 1, 1.0, 0.0, cv::BORDER_REPLICATE);
  } else {
    cv::Sobel(image, g.dx, CV_32F, 1, 0, options.sobel_aperture, 1.0, 0.0, cv::BORDER_REPLICATE);
    cv::Sobel(image, g.dy, CV_32F, 0, 1, options.sobel_aperture, 1.0, 0.0, cv::BORDER_REPLICATE);
  }
  return g;
}

absl::Status FrameDerivativesOptions::Check() const {
  if (absl::Status s = smoothing.Check(); !s.ok()) return PrefixField(s, "smoothing");
  if (absl::Status s = gradient.Check(); !s.ok()) return PrefixField(s, "gradient");
  return absl::OkStatus();
}

double FrameDerivatives::MeanSquaredGradient(double scale) const {
  const cv::Mat& dx = gradients.dx;
  const cv::Mat& dy = gradients.dy;
  if (dx.rows < 3 || dx.cols < 3) return 0.0;
  const cv::Rect interior(1, 1, dx.cols - 2, dx.rows - 2);
  const double sum = cv::sum(dx(interior).mul(dx(interior)))[0] + cv::sum(dy(interior).mul(dy(interior)))[0];
  return sum / (static_cast<double>(interior.area()) * scale * scale);
}

absl::StatusOr<FrameDerivatives> ComputeFrameDerivatives(const cv::Mat& gray, const FrameDerivativesOptions& options) {
  if (absl::Status s = options.Check(); !s.ok()) return s;
  FrameDerivatives d;
  d.gray = gray;
  Stopwatch smooth_watch;
  absl::StatusOr<cv::Mat> smoothed = Smooth(gray, options.smoothing);
  if (!smoothed.ok()) return smoothed.status();
  d.smoothed = *std::move(smoothed);
  d.smooth_micros = smooth_watch.ElapsedMicros();
  Stopwatch gradient_watch;
  absl::StatusOr<ImageGradients> gradients = ComputeGradients(d.smoothed, options.gradient);
  if (!gradients.ok()) return gradients.status();
  d.gradients = *std::move(gradients);
  d.gradient_micros = gradient_watch.ElapsedMicros();
  return d;
}

}  // namespace marrt
