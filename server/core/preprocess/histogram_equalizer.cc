#include "server/core/preprocess/histogram_equalizer.h"

#include <glog/logging.h>

#include "server/core/preprocess/input_checks.h"
#include "server/core/util/field_error.h"
#include "server/core/util/timing.h"

namespace marrt {
namespace {

double StdDev(const cv::Mat& gray) {
  cv::Scalar mean, stddev;
  cv::meanStdDev(gray, mean, stddev);
  return stddev[0];
}

}  // namespace

const char* EqualizationMethodName(EqualizationMethod method) {
  switch (method) {
    case EqualizationMethod::kNone: return "none";
    case EqualizationMethod::kGlobal: return "global";
    case EqualizationMethod::kClahe: return "clahe";
  }
  return "unknown";
}

absl::Status HistogramEqualizerOptions::Check() const {
  if (!(clip_limit > 0.0)) return InvalidField("clip_limit", "must be > 0");
  if (tiles_x < 1 || tiles_x > 64) return InvalidField("tiles_x", "must be in [1, 64]");
  if (tiles_y < 1 || tiles_y > 64) return InvalidField("tiles_y", "must be in [1, 64]");
  return absl::OkStatus();
}

HistogramEqualizer::HistogramEqualizer(const HistogramEqualizerOptions& options) : options_(options) {
  const absl::Status status = options.Check();
  CHECK(status.ok()) << status;
  if (options_.method == EqualizationMethod::kClahe) {
    clahe_ = cv::createCLAHE(options_.clip_limit, cv::Size(options_.tiles_x, options_.tiles_y));
  }
}

absl::StatusOr<HistogramEqualizer> HistogramEqualizer::Create(const HistogramEqualizerOptions& options) {
  if (absl::Status s = options.Check(); !s.ok()) return s;
  return HistogramEqualizer(options);
}

absl::StatusOr<EqualizedImage> HistogramEqualizer::Apply(const cv::Mat& gray) {
  if (absl::Status s = RequireGray8(gray, "image"); !s.ok()) return s;
  Stopwatch watch;
  EqualizedImage out;
  out.report.method = options_.method;
  switch (options_.method) {
    case EqualizationMethod::kNone: out.image = gray.clone(); break;
    case EqualizationMethod::kGlobal: cv::equalizeHist(gray, out.image); break;
    case EqualizationMethod::kClahe: clahe_->apply(gray, out.image); break;
  }
  out.report.micros = watch.ElapsedMicros();
  out.report.contrast_before = StdDev(gray);
  out.report.contrast_after = StdDev(out.image);
  return out;
}

}  // namespace marrt
