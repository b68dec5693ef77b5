#include "server/core/preprocess/gradient_calculator.h"

#include <cstdint>
#include <vector>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "server/core/preprocess/input_checks.h"
#include "server/core/util/field_error.h"
#include "server/core/util/timing.h"

namespace marrt {
namespace {

// Rows [range) of the fused 3x3 derivative of the CV_8UC1 `src` into the CV_16SC2 `dst`: per row,
// the vertical pass gives the smoothed sum (A, B, A) and the difference (down - up) of the three
// rows, the horizontal pass the difference of the sums (dx) and the smoothed differences (dy),
// stored interleaved. Rows and columns beyond the image are reflected (BORDER_REFLECT_101).
// Sobel is (A, B) = (1, 2), Scharr (3, 10); both fit int16 for 8-bit input (|d| <= 16 · 255).
template <int A, int B>
void DerivativeRows(const cv::Mat& src, const cv::Range& range, cv::Mat* dst) {
  const int rows = src.rows, cols = src.cols;
  std::vector<int16_t> buffer(2 * (static_cast<size_t>(cols) + 2));
  int16_t* __restrict__ sum = buffer.data() + 1;  // indices -1 .. cols
  int16_t* __restrict__ diff = sum + cols + 2;
  const int left = cols > 1 ? 1 : 0, right = cols > 1 ? cols - 2 : 0;
  for (int y = range.start; y < range.end; ++y) {
    const uchar* __restrict__ up = src.ptr<uchar>(y > 0 ? y - 1 : (rows > 1 ? 1 : 0));
    const uchar* __restrict__ mid = src.ptr<uchar>(y);
    const uchar* __restrict__ down = src.ptr<uchar>(y < rows - 1 ? y + 1 : (rows > 1 ? rows - 2 : 0));
    for (int x = 0; x < cols; ++x) {
      sum[x] = static_cast<int16_t>(A * (up[x] + down[x]) + B * mid[x]);
      diff[x] = static_cast<int16_t>(down[x] - up[x]);
    }
    sum[-1] = sum[left];
    sum[cols] = sum[right];
    diff[-1] = diff[left];
    diff[cols] = diff[right];
    int16_t* __restrict__ out = dst->ptr<int16_t>(y);
    for (int x = 0; x < cols; ++x) {
      out[2 * x] = static_cast<int16_t>(sum[x + 1] - sum[x - 1]);
      out[2 * x + 1] = static_cast<int16_t>(A * (diff[x - 1] + diff[x + 1]) + B * diff[x]);
    }
  }
}

}  // namespace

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
  if (gradient.op == GradientOperator::kSobel && gradient.sobel_aperture != 3) {
    return InvalidField("gradient.sobel_aperture", "must be 3: the per-frame derivatives are 3x3 (Sobel or Scharr)");
  }
  if (margin_px < 0 || margin_px > 256) return InvalidField("margin_px", "must be in [0, 256]");
  return absl::OkStatus();
}

bool FrameDerivatives::Of(const cv::Mat& image) const {
  return !gray.empty() && gray.data == image.data && gray.size() == image.size() && gray.step == image.step &&
         gray.type() == image.type();
}

absl::StatusOr<FrameDerivatives> ComputeFrameDerivatives(const cv::Mat& gray, const FrameDerivativesOptions& options) {
  if (absl::Status s = options.Check(); !s.ok()) return s;
  if (absl::Status s = RequireGray8(gray, "image"); !s.ok()) return s;
  FrameDerivatives d;
  d.gray = gray;
  d.gradient = options.gradient;
  d.margin_px = options.margin_px;
  Stopwatch smooth_watch;
  if (options.smoothing.kernel == SmoothingKernel::kNone) {
    d.smoothed = gray;
  } else {
    absl::StatusOr<cv::Mat> smoothed = Smooth(gray, options.smoothing);
    if (!smoothed.ok()) return smoothed.status();
    d.smoothed = *std::move(smoothed);
  }
  d.smooth_micros = smooth_watch.ElapsedMicros();

  Stopwatch gradient_watch;
  const int m = options.margin_px, rows = gray.rows, cols = gray.cols;
  cv::Mat buffer(rows + 2 * m, cols + 2 * m, CV_16SC2);
  if (m > 0) {  // only the margin: the fused pass writes every pixel inside it
    buffer.rowRange(0, m).setTo(cv::Scalar::all(0));
    buffer.rowRange(rows + m, rows + 2 * m).setTo(cv::Scalar::all(0));
    buffer(cv::Rect(0, m, m, rows)).setTo(cv::Scalar::all(0));
    buffer(cv::Rect(cols + m, m, m, rows)).setTo(cv::Scalar::all(0));
  }
  d.dxdy = buffer(cv::Rect(m, m, cols, rows));
  const cv::Mat& src = d.smoothed;
  cv::Mat& dst = d.dxdy;
  // Rows are independent: split them over OpenCV's threads, as cv::buildOpticalFlowPyramid does.
  if (options.gradient.op == GradientOperator::kScharr) {
    cv::parallel_for_(cv::Range(0, rows), [&](const cv::Range& r) { DerivativeRows<3, 10>(src, r, &dst); });
  } else {
    cv::parallel_for_(cv::Range(0, rows), [&](const cv::Range& r) { DerivativeRows<1, 2>(src, r, &dst); });
  }
  d.gradient_micros = gradient_watch.ElapsedMicros();
  return d;
}

}  // namespace marrt
