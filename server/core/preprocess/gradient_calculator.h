// Image Gradient Calculator (IGraC, thesis 4.2.6 / 5.2.6): horizontal and vertical derivatives
// of a grey frame by the Sobel [SOBEL&FELDMAN 1968] or Scharr 3x3 operators (Scharr: better
// rotational symmetry at the same cost), in two forms:
//   ComputeGradients         two CV_32F planes, any aperture, for stand-alone use;
//   ComputeFrameDerivatives  FrameDerivatives, the per-frame form the pipeline computes ONCE, right
//                            after the frame is converted (Pre-processor stage `igrac`), and shares:
//                            the KLT pyramid takes it as its level 0 (FeaM: bit-identical to what
//                            cv::buildOpticalFlowPyramid computes), Shi-Tomasi builds its structure
//                            tensor from it (FeEx), and ShaCal's gradient-energy measure averages it
//                            (FraDe). Its layout is the one KLT reads: one CV_16SC2 image of (dx, dy)
//                            pairs, reflected borders, inside a zero margin, so nothing is converted
//                            or copied on the way; one fused pass computes both directions.
// Complexity: t = k_IGraC · W_IGraC · P, W_IGraC = 2 (one derivative per direction), each a
// separable 3-tap smoothing times a 3-tap difference (the fused pass shares the row sums).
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
  // ICon before the gradients; none by default: the tracker's KLT works on the frame itself (its
  // level 0 is `smoothed`, the image the derivatives are of).
  ConvolverOptions smoothing = [] {
    ConvolverOptions o;
    o.kernel = SmoothingKernel::kNone;
    return o;
  }();
  // A 3x3 operator (Scharr, or Sobel with aperture 3). Scharr by default: KLT's solver expects
  // Scharr's scale, so the pipeline can only share Scharr derivatives with the pyramid.
  GradientOptions gradient = [] {
    GradientOptions o;
    o.op = GradientOperator::kScharr;
    return o;
  }();
  // Zero pixels kept around `dxdy` in its buffer, on every side, in [0, 256]: KLT windows that
  // overhang the frame read them (cv::buildOpticalFlowPyramid pads by the window size), so a
  // margin of at least the KLT window lets the pyramid use the derivatives without a copy.
  int margin_px = 0;
  absl::Status Check() const;  // fields prefixed "smoothing." / "gradient."
};

// Everything per frame the later stages share.
struct FrameDerivatives {
  cv::Mat gray;      // the input, CV_8UC1 (not copied)
  cv::Mat smoothed;  // the ICon output, CV_8UC1; `gray` itself when the smoothing is kNone
  // The IGraC output of `smoothed`: CV_16SC2, (dI/dx, dI/dy) per pixel, unnormalised (×
  // GradientScale(gradient)), exact integers; image borders reflected (BORDER_REFLECT_101, as
  // cv::buildOpticalFlowPyramid and cv::goodFeaturesToTrack do); a view into a buffer with
  // `margin_px` zero pixels on every side.
  cv::Mat dxdy;
  GradientOptions gradient;
  int margin_px = 0;
  int64_t smooth_micros = 0;
  int64_t gradient_micros = 0;

  // Whether these are the derivatives of `image` (the very same pixels), so a caller handed an
  // image and this frame's derivatives can tell whether it may use them.
  bool Of(const cv::Mat& image) const;
};

// `gray`: CV_8UC1, non-empty (InvalidField("image", ...) otherwise).
absl::StatusOr<FrameDerivatives> ComputeFrameDerivatives(const cv::Mat& gray, const FrameDerivativesOptions& options);

}  // namespace marrt
