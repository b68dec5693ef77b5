// Sharpness Calculator (ShaCal, thesis 4.2.7 / 5.2.7): how sharp a grey frame is, so the Frame
// Decimator can drop motion-blurred frames before they spoil feature extraction and matching.
// Four measures, each larger for a sharper image:
//   gradient energy        Nistér's form on IGraC's derivatives (the Tenengrad measure): mean over
//                          the interior of (dx² + dy²) / s², the frame's 3x3 Scharr (or Sobel)
//                          derivatives normalised by the operator's scale s to grey levels per
//                          pixel, (grey levels)². It reads the frame's shared FrameDerivatives
//                          (gradient_calculator.h), so in the pipeline it costs one O(P)
//                          reduction and no derivative pass of its own: FraDe's default measure.
//   Nistér [NISTÉR 2001]   mean over the interior of (I(x+1,y) − I(x,y))² + (I(x,y+1) − I(x,y))²,
//                          the mean square of the finite-difference derivatives, (grey levels)².
//   variance of Laplacian  variance of the 4-neighbour Laplacian (cv::Laplacian, ksize 1) over
//                          the image, (grey levels)².
//   Fulton [FULTON 2007]   high-frequency energy fraction of the spectrum. Definition used here:
//                          the frame, less its mean, times a Hann window (so the periodic border
//                          seam adds no spurious high frequencies), is transformed by a 2-D DFT
//                          F(u,v); with the radial frequency r(u,v) = sqrt((u/W)² + (v/H)²) in
//                          cycles per pixel (u, v centred),
//                              fraction = Σ_{r > r_c} |F|² / Σ_{r > 0} |F|²,  in [0, 1],
//                          r_c = fft_cutoff_cycles_per_px (default 1/8: detail finer than 8 px).
// Complexity: t = k_ShaCal · (iw / ps) · ih; ps = 2 for the FFT measure (the real input's
// spectrum is symmetric, half of it is computed; k_ShaCal holds the log factor of the FFT) and
// ps = 1 for the finite-difference measures (the gradient energy from shared derivatives is
// the sum alone: t_IGraC was paid once for the frame).
#pragma once

#include <cstdint>

#include <opencv2/core.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "server/core/preprocess/gradient_calculator.h"

namespace marrt {

enum class SharpnessMeasure { kGradientEnergy, kNister, kLaplacianVariance, kFftHighFrequency };

const char* SharpnessMeasureName(SharpnessMeasure measure);

struct SharpnessOptions {
  bool gradient_energy = true;
  bool nister = true;
  bool laplacian_variance = true;
  bool fft_high_frequency = true;
  // Fulton measure: cutoff radial frequency, cycles per pixel, in (0, 0.5).
  double fft_cutoff_cycles_per_px = 0.125;
  // Fulton measure: the frame is first shrunk (area averaging) so its longer side is at most
  // this many pixels (bounds the FFT's cost); 0 = never. Shrinking by s scales the cutoff by s
  // so the measure stays in full-resolution cycles per pixel (as long as s·r_c < 0.5).
  int fft_max_side_px = 0;
  absl::Status Check() const;
};

struct SharpnessReport {
  double gradient_energy = 0.0;     // 0 when not computed
  double nister = 0.0;              // 0 when not computed
  double laplacian_variance = 0.0;  // 0 when not computed
  double fft_high_frequency = 0.0;  // 0 when not computed
  int64_t micros = 0;

  double Value(SharpnessMeasure measure) const;
};

// `gray`: CV_8UC1, at least 3x3 (InvalidField("image", ...) otherwise). Stand-alone: the gradient
// energy takes the frame's derivatives itself (FrameDerivativesOptions' defaults: Scharr, no
// smoothing, what the pipeline shares).
absl::StatusOr<SharpnessReport> MeasureSharpness(const cv::Mat& gray, const SharpnessOptions& options);

// The same from the frame's shared derivatives: the gradient energy averages `frame.dxdy`, the
// other measures read `frame.gray`.
absl::StatusOr<SharpnessReport> MeasureSharpness(const FrameDerivatives& frame, const SharpnessOptions& options);

// The single measures (same preconditions, CHECKed).
double GradientEnergy(const FrameDerivatives& frame);
double NisterSharpness(const cv::Mat& gray);
double LaplacianVariance(const cv::Mat& gray);
double FftHighFrequencyFraction(const cv::Mat& gray, double cutoff_cycles_per_px);

}  // namespace marrt
