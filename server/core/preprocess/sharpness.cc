#include "server/core/preprocess/sharpness.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include <glog/logging.h>
#include <opencv2/imgproc.hpp>

#include "server/core/util/field_error.h"
#include "server/core/util/timing.h"

namespace marrt {
namespace {

bool Usable(const cv::Mat& gray) { return !gray.empty() && gray.type() == CV_8UC1 && gray.rows >= 3 && gray.cols >= 3; }

}  // namespace

const char* SharpnessMeasureName(SharpnessMeasure measure) {
  switch (measure) {
    case SharpnessMeasure::kGradientEnergy: return "gradient_energy";
    case SharpnessMeasure::kNister: return "nister";
    case SharpnessMeasure::kLaplacianVariance: return "laplacian_variance";
    case SharpnessMeasure::kFftHighFrequency: return "fft_high_frequency";
  }
  return "unknown";
}

absl::Status SharpnessOptions::Check() const {
  if (!(fft_cutoff_cycles_per_px > 0.0 && fft_cutoff_cycles_per_px < 0.5)) {
    return InvalidField("fft_cutoff_cycles_per_px", "must be in (0, 0.5)");
  }
  if (fft_max_side_px < 0 || (fft_max_side_px > 0 && fft_max_side_px < 16)) {
    return InvalidField("fft_max_side_px", "must be 0 (never shrink) or >= 16");
  }
  return absl::OkStatus();
}

double SharpnessReport::Value(SharpnessMeasure measure) const {
  switch (measure) {
    case SharpnessMeasure::kGradientEnergy: return gradient_energy;
    case SharpnessMeasure::kNister: return nister;
    case SharpnessMeasure::kLaplacianVariance: return laplacian_variance;
    case SharpnessMeasure::kFftHighFrequency: return fft_high_frequency;
  }
  return 0.0;
}

double GradientEnergy(const FrameDerivatives& frame) {
  const cv::Mat& d = frame.dxdy;
  CHECK(d.type() == CV_16SC2 && d.rows >= 3 && d.cols >= 3);
  // Exact integer sums, one division at the end: the same value whoever computed the
  // derivatives. A square is at most 4080² < 2^24, so 256 of them fit a uint32 (a chunk the
  // compiler vectorises), and the chunks add up in a uint64.
  constexpr int kChunk = 256;
  const int begin = 2, end = 2 * (d.cols - 1);  // the interior's (dx, dy) values of a row
  uint64_t sum = 0;
  for (int y = 1; y < d.rows - 1; ++y) {
    const int16_t* row = d.ptr<int16_t>(y);
    for (int i = begin; i < end; i += kChunk) {
      const int stop = std::min(end, i + kChunk);
      uint32_t chunk = 0;
      for (int j = i; j < stop; ++j) chunk += static_cast<uint32_t>(row[j] * row[j]);
      sum += chunk;
    }
  }
  const double s = GradientScale(frame.gradient);
  return static_cast<double>(sum) / (static_cast<double>(d.rows - 2) * (d.cols - 2) * s * s);
}

double NisterSharpness(const cv::Mat& gray) {
  CHECK(Usable(gray));
  // Forward differences over the pixels whose right and lower neighbours exist.
  cv::Mat f;
  gray.convertTo(f, CV_32F);
  const int w = f.cols - 1, h = f.rows - 1;
  const cv::Mat base = f(cv::Rect(0, 0, w, h));
  const cv::Mat dx = f(cv::Rect(1, 0, w, h)) - base;
  const cv::Mat dy = f(cv::Rect(0, 1, w, h)) - base;
  const double sum = cv::sum(dx.mul(dx))[0] + cv::sum(dy.mul(dy))[0];
  return sum / (static_cast<double>(w) * h);
}

double LaplacianVariance(const cv::Mat& gray) {
  CHECK(Usable(gray));
  cv::Mat lap;
  cv::Laplacian(gray, lap, CV_32F, 1, 1.0, 0.0, cv::BORDER_REPLICATE);
  cv::Scalar mean, stddev;
  cv::meanStdDev(lap, mean, stddev);
  return stddev[0] * stddev[0];
}

double FftHighFrequencyFraction(const cv::Mat& gray, double cutoff_cycles_per_px) {
  CHECK(Usable(gray));
  cv::Mat f;
  gray.convertTo(f, CV_32F);
  f -= cv::mean(f)[0];
  cv::Mat window;
  cv::createHanningWindow(window, f.size(), CV_32F);
  f = f.mul(window);
  cv::Mat spectrum;
  cv::dft(f, spectrum, cv::DFT_COMPLEX_OUTPUT);
  const int w = spectrum.cols, h = spectrum.rows;
  const double r2_cut = cutoff_cycles_per_px * cutoff_cycles_per_px;
  double high = 0.0, total = 0.0;
  for (int v = 0; v < h; ++v) {
    const double fv = static_cast<double>(v <= h / 2 ? v : v - h) / h;
    const cv::Vec2f* row = spectrum.ptr<cv::Vec2f>(v);
    for (int u = 0; u < w; ++u) {
      const double fu = static_cast<double>(u <= w / 2 ? u : u - w) / w;
      const double r2 = fu * fu + fv * fv;
      if (r2 == 0.0) continue;
      const double e = static_cast<double>(row[u][0]) * row[u][0] + static_cast<double>(row[u][1]) * row[u][1];
      total += e;
      if (r2 > r2_cut) high += e;
    }
  }
  return total > 0.0 ? high / total : 0.0;
}

namespace {

// Every measure but the gradient energy, which the callers below add from their derivatives.
SharpnessReport MeasureImage(const cv::Mat& gray, const SharpnessOptions& options) {
  SharpnessReport report;
  if (options.nister) report.nister = NisterSharpness(gray);
  if (options.laplacian_variance) report.laplacian_variance = LaplacianVariance(gray);
  if (options.fft_high_frequency) {
    const int side = std::max(gray.cols, gray.rows);
    if (options.fft_max_side_px > 0 && side > options.fft_max_side_px) {
      const double s = static_cast<double>(side) / options.fft_max_side_px;
      cv::Mat small;
      cv::resize(gray, small, cv::Size(), 1.0 / s, 1.0 / s, cv::INTER_AREA);
      report.fft_high_frequency = FftHighFrequencyFraction(small, std::min(0.49, options.fft_cutoff_cycles_per_px * s));
    } else {
      report.fft_high_frequency = FftHighFrequencyFraction(gray, options.fft_cutoff_cycles_per_px);
    }
  }
  return report;
}

}  // namespace

absl::StatusOr<SharpnessReport> MeasureSharpness(const cv::Mat& gray, const SharpnessOptions& options) {
  if (absl::Status s = options.Check(); !s.ok()) return s;
  if (!Usable(gray)) return InvalidField("image", "must be a CV_8UC1 image of at least 3x3");
  Stopwatch watch;
  SharpnessReport report = MeasureImage(gray, options);
  if (options.gradient_energy) {
    absl::StatusOr<FrameDerivatives> frame = ComputeFrameDerivatives(gray, FrameDerivativesOptions{});
    if (!frame.ok()) return frame.status();
    report.gradient_energy = GradientEnergy(*frame);
  }
  report.micros = watch.ElapsedMicros();
  return report;
}

absl::StatusOr<SharpnessReport> MeasureSharpness(const FrameDerivatives& frame, const SharpnessOptions& options) {
  if (absl::Status s = options.Check(); !s.ok()) return s;
  if (!Usable(frame.gray) || frame.dxdy.size() != frame.gray.size() || frame.dxdy.type() != CV_16SC2) {
    return InvalidField("image", "must be a CV_8UC1 image of at least 3x3 with its CV_16SC2 derivatives");
  }
  Stopwatch watch;
  SharpnessReport report = MeasureImage(frame.gray, options);
  if (options.gradient_energy) report.gradient_energy = GradientEnergy(frame);
  report.micros = watch.ElapsedMicros();
  return report;
}

}  // namespace marrt
