// Histogram Equalizer (HEqual, thesis 4.2.4 / 5.2.4): spreads the grey levels of a GRAY8 frame so
// that low-contrast scenes still show the local contrast the Feature Extractor looks for. Global
// equalisation maps every pixel through the image's cumulative histogram; CLAHE (contrast-limited
// adaptive equalisation, OpenCV) does it per tile with a clipped histogram, interpolating
// between tiles, which keeps noise in flat regions from being amplified.
// Complexity: t = (k_HistComp + k_HEqual)·P + a (histogram of P pixels, a = 256 levels of table),
// CLAHE: the same per tile plus a bilinear blend, still linear in P.
#pragma once

#include <cstdint>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace marrt {

enum class EqualizationMethod { kNone, kGlobal, kClahe };

const char* EqualizationMethodName(EqualizationMethod method);

struct HistogramEqualizerOptions {
  EqualizationMethod method = EqualizationMethod::kClahe;
  // CLAHE: histogram bins are clipped at clip_limit × (tile pixels / 256); > 0.
  double clip_limit = 2.0;
  // CLAHE: the frame is split into tiles_x × tiles_y tiles; each in [1, 64].
  int tiles_x = 8;
  int tiles_y = 8;
  absl::Status Check() const;
};

struct HistogramEqualizerReport {
  EqualizationMethod method = EqualizationMethod::kNone;
  double contrast_before = 0.0;  // standard deviation of the grey levels
  double contrast_after = 0.0;
  int64_t micros = 0;
};

struct EqualizedImage {
  cv::Mat image;  // CV_8UC1, same size
  HistogramEqualizerReport report;
};

// Holds the CLAHE object (its tile buffers are reused frame to frame); not thread-safe.
class HistogramEqualizer {
 public:
  // CHECK-fails on options that do not pass Check(); use Create() on client options.
  explicit HistogramEqualizer(const HistogramEqualizerOptions& options);
  static absl::StatusOr<HistogramEqualizer> Create(const HistogramEqualizerOptions& options);

  // `gray`: non-empty CV_8UC1, else InvalidField("image", ...).
  absl::StatusOr<EqualizedImage> Apply(const cv::Mat& gray);

  const HistogramEqualizerOptions& options() const { return options_; }

 private:
  HistogramEqualizerOptions options_;
  cv::Ptr<cv::CLAHE> clahe_;
};

}  // namespace marrt
