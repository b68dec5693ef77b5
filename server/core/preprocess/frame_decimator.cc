#include "server/core/preprocess/frame_decimator.h"

#include <algorithm>
#include <vector>

#include <glog/logging.h>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "server/core/preprocess/input_checks.h"
#include "server/core/util/field_error.h"
#include "server/core/util/timing.h"

namespace marrt {
namespace {

SharpnessOptions OnlyMeasure(SharpnessOptions options, SharpnessMeasure measure) {
  options.gradient_energy = measure == SharpnessMeasure::kGradientEnergy;
  options.nister = measure == SharpnessMeasure::kNister;
  options.laplacian_variance = measure == SharpnessMeasure::kLaplacianVariance;
  options.fft_high_frequency = measure == SharpnessMeasure::kFftHighFrequency;
  return options;
}

// CHECKs the whole options before the members built from them.
const ShotBoundaryDetectorOptions& CheckedShotBoundaryOptions(const FrameDecimatorOptions& options) {
  const absl::Status status = options.Check();
  CHECK(status.ok()) << status;
  return options.shot_boundary;
}

}  // namespace

const char* FrameReasonName(FrameReason reason) {
  switch (reason) {
    case FrameReason::kFirstFrame: return "FIRST_FRAME";
    case FrameReason::kOrdinary: return "ORDINARY";
    case FrameReason::kShotBoundary: return "SHOT_BOUNDARY";
    case FrameReason::kBlurred: return "BLURRED";
    case FrameReason::kNoMotion: return "NO_MOTION";
  }
  return "UNKNOWN";
}

absl::Status FrameDecimatorOptions::Check() const {
  if (!(blur_ratio > 0.0 && blur_ratio <= 1.0)) return InvalidField("blur_ratio", "must be in (0, 1]");
  if (sharpness_window < 1) return InvalidField("sharpness_window", "must be >= 1");
  if (min_history < 1 || min_history > sharpness_window) {
    return InvalidField("min_history", "must be in [1, sharpness_window]");
  }
  if (!(min_motion_px >= 0.0)) return InvalidField("min_motion_px", "must be >= 0");
  if (!(max_static_mad >= 0.0)) return InvalidField("max_static_mad", "must be >= 0");
  if (absl::Status s = sharpness.Check(); !s.ok()) return PrefixField(s, "sharpness");
  if (absl::Status s = disparity.Check(); !s.ok()) return PrefixField(s, "disparity");
  if (absl::Status s = shot_boundary.Check(); !s.ok()) return PrefixField(s, "shot_boundary");
  return absl::OkStatus();
}

FrameDecimator::FrameDecimator(const FrameDecimatorOptions& options)
    : options_(options), shot_detector_(CheckedShotBoundaryOptions(options)) {}

absl::StatusOr<FrameDecimator> FrameDecimator::Create(const FrameDecimatorOptions& options) {
  if (absl::Status s = options.Check(); !s.ok()) return s;
  return FrameDecimator(options);
}

void FrameDecimator::Reset() {
  shot_detector_.Reset();
  sharpness_history_.clear();
  last_kept_.release();
  seen_first_ = false;
}

double FrameDecimator::MedianSharpness() const {
  if (static_cast<int>(sharpness_history_.size()) < options_.min_history) return 0.0;
  std::vector<double> v(sharpness_history_.begin(), sharpness_history_.end());
  const size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid), v.end());
  return v[mid];
}

absl::StatusOr<FrameDecimationReport> FrameDecimator::Process(const cv::Mat& gray) { return Measure(gray, nullptr); }

absl::StatusOr<FrameDecimationReport> FrameDecimator::Process(const FrameDerivatives& frame) {
  return Measure(frame.gray, &frame);
}

absl::StatusOr<FrameDecimationReport> FrameDecimator::Measure(const cv::Mat& gray, const FrameDerivatives* frame) {
  if (absl::Status s = RequireGray8(gray, "image"); !s.ok()) return s;
  if (!last_kept_.empty() && gray.size() != last_kept_.size()) {
    return InvalidField("image", absl::StrCat("is ", gray.cols, "x", gray.rows, " but the stream's frames are ",
                                              last_kept_.cols, "x", last_kept_.rows));
  }
  Stopwatch watch;
  FrameMeasurements m;
  absl::StatusOr<ShotBoundaryReport> shot = shot_detector_.Process(gray);
  if (!shot.ok()) return shot.status();
  m.shot = *shot;
  const SharpnessOptions only = OnlyMeasure(options_.sharpness, options_.sharpness_measure);
  absl::StatusOr<SharpnessReport> sharpness = frame ? MeasureSharpness(*frame, only) : MeasureSharpness(gray, only);
  if (!sharpness.ok()) return sharpness.status();
  m.sharpness = sharpness->Value(options_.sharpness_measure);
  if (!last_kept_.empty() && !m.shot.cut) {
    absl::StatusOr<ImageShift> shift = EstimateImageShift(last_kept_, gray, options_.disparity);
    if (!shift.ok()) return shift.status();
    m.has_shift = true;
    m.shift_from_last_kept = *shift;
  }
  FrameDecimationReport report = Decide(m, gray);
  report.micros = watch.ElapsedMicros();
  return report;
}

FrameDecimationReport FrameDecimator::Decide(const FrameMeasurements& measurements, const cv::Mat& gray) {
  FrameDecimationReport r;
  r.measurements = measurements;
  const auto keep = [&](FrameReason reason, std::string text) {
    r.decision = FrameDecision::kKeep;
    r.reason = reason;
    r.text = std::move(text);
    if (!gray.empty()) last_kept_ = gray.clone();
  };
  const auto drop = [&](FrameReason reason, std::string text) {
    r.decision = FrameDecision::kDrop;
    r.reason = reason;
    r.text = std::move(text);
  };
  const double sharpness = measurements.sharpness;
  if (!seen_first_) {
    seen_first_ = true;
    keep(FrameReason::kFirstFrame, "first frame of the stream");
  } else if (measurements.shot.cut) {
    sharpness_history_.clear();
    keep(FrameReason::kShotBoundary,
         absl::StrFormat("shot boundary: NCC %.3f < %.3f and histogram distance %.3f > %.3f", measurements.shot.ncc,
                         options_.shot_boundary.max_ncc, measurements.shot.histogram_distance,
                         options_.shot_boundary.min_histogram_distance));
  } else {
    r.median_sharpness = MedianSharpness();
    const ImageShift& s = measurements.shift_from_last_kept;
    if (r.median_sharpness > 0.0 && sharpness < options_.blur_ratio * r.median_sharpness) {
      drop(FrameReason::kBlurred, absl::StrFormat("blurred: %s sharpness %.4g < %.2f x running median %.4g",
                                                  SharpnessMeasureName(options_.sharpness_measure), sharpness,
                                                  options_.blur_ratio, r.median_sharpness));
    } else if (measurements.has_shift && s.Magnitude() < options_.min_motion_px && s.mad < options_.max_static_mad) {
      drop(FrameReason::kNoMotion,
           absl::StrFormat("no motion: shift (%d, %d) px from the last kept frame, residual MAD %.3f < %.3f", s.shift.x,
                           s.shift.y, s.mad, options_.max_static_mad));
    } else {
      keep(FrameReason::kOrdinary, measurements.has_shift
                                       ? absl::StrFormat("kept: shift (%d, %d) px, MAD %.3f, sharpness %.4g", s.shift.x,
                                                         s.shift.y, s.mad, sharpness)
                                       : absl::StrFormat("kept: sharpness %.4g", sharpness));
    }
  }
  sharpness_history_.push_back(sharpness);
  while (static_cast<int>(sharpness_history_.size()) > options_.sharpness_window) sharpness_history_.pop_front();
  return r;
}

}  // namespace marrt
