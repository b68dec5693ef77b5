// Image Gradient Calculator (IGraC, thesis 4.2.6 / 5.2.6): horizontal and vertical derivatives
// of a grey frame by the Sobel [SOBEL&FELDMAN 1968] or Scharr 3x3 operators (Scharr: better
// rotational symmetry at the same cost), and FrameDerivatives: the smoothed frame (ICon) and its
// gradients computed once per frame so the pyramid, the Feature Extractor and the Sharpness
// Calculator share them instead of each recomputing.
// Complexity: t = k_IGraC · W_IGraC · P, W_IGraC = 2 (one pass per direction), each a separable
// 3-tap smoothing times a 3-tap difference.
#pragma once

#include <cstdint>

#include <opencv2/core.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "server/core/preprocess/image_convolver.h"

namespace marrt {

enum class GradientOperator { kSobel, kScharr };

const char* GradientOperatorName(GradientOperator op);

struct GradientOptions {
  GradientOperator op = GradientOperator::kSobel;
  // Sobel aperture: 1, 3, 5 or 7 (Scharr is always 3x3 and ignores it).
  int sobel_aperture = 3;
  absl::Status Check() const;
};

// dI/dx and dI/dy, CV_32FC1, unnormalised operator output (Sobel 3x3: 8× the slope per pixel,
// Scharr: 32×), replicated borders.
struct ImageGradients {
  cv::Mat dx;
  cv::Mat dy;
};

// `image`: CV_8UC1 or CV_32FC1, non-empty.
absl::StatusOr<ImageGradients> ComputeGradients(const cv::Mat& image, const GradientOptions& options);

// Slope per pixel for a unit-step ramp the operator returns (8 for Sobel 3x3, 32 for Scharr), so
// callers can normalise to grey levels per pixel.
double GradientScale(const GradientOptions& options);

struct FrameDerivativesOptions {
  ConvolverOptions smoothing;  // applied before the gradients; kernel kNone to skip
  GradientOptions gradient;
  absl::Status Check() const;  // fields prefixed "smoothing." / "gradient."
};

// Everything per-frame the later stages share. `gray` is the input (not copied), `smoothed`
// the ICon output (same depth as gray), dx/dy the IGraC output of `smoothed`.
struct FrameDerivatives {
  cv::Mat gray;
  cv::Mat smoothed;
  ImageGradients gradients;
  int64_t smooth_micros = 0;
  int64_t gradient_micros = 0;

  // Mean of (dx² + dy²) / scale² over the interior (borders excluded), in (grey levels/px)².
  double MeanSquaredGradient(double scale) const;
};

absl::StatusOr<FrameDerivatives> ComputeFrameDerivatives(const cv::Mat& gray, const FrameDerivativesOptions& options);

}  // namespace marrt
