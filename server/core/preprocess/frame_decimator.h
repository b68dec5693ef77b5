// Frame Decimator (FraDe, thesis 4.2.10 / 5.2.10): keeps or drops each frame from the Sharpness
// Calculator, the Disparity Estimator and the Shot Boundary Detector, with the reason, so the
// rest of the pipeline works on fewer and better frames. In order:
//   a shot boundary        keep, reason kShotBoundary: tracking must relocalise or start a new
//                          map; the sharpness history restarts with the new shot;
//   blurred                drop when sharpness < blur_ratio × the median sharpness of the last
//                          sharpness_window frames of this shot (needs min_history of them);
//   no motion              drop when the shift from the last kept frame is below
//                          min_motion_px and its residual MAD below max_static_mad (the same
//                          view again: no new parallax);
//   otherwise keep (kFirstFrame for the very first).
// Disparity is measured against the last kept frame, so slow motion accumulates until it counts.
// In the pipeline the decimator is handed the frame's shared derivatives (IGraC, computed once
// per frame by the Pre-processor, stage `igrac`): the default sharpness, ShaCal's gradient energy,
// is then their mean square and no derivative pass of its own.
// Complexity: t = k_FraDe + t_ShaCal + t_DiEst + t_ShoBouD (the decision itself is O(window));
// with shared derivatives t_ShaCal is one O(P) sum.
#pragma once

#include <cstdint>
#include <deque>
#include <string>

#include <opencv2/core.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "server/core/preprocess/disparity_estimator.h"
#include "server/core/preprocess/gradient_calculator.h"
#include "server/core/preprocess/sharpness.h"
#include "server/core/preprocess/shot_boundary_detector.h"

namespace marrt {

enum class FrameDecision { kKeep, kDrop };

enum class FrameReason {
  kFirstFrame,    // keep
  kOrdinary,      // keep
  kShotBoundary,  // keep; a new shot starts here
  kBlurred,       // drop
  kNoMotion,      // drop
};

const char* FrameReasonName(FrameReason reason);  // "FIRST_FRAME", "BLURRED", ...

struct FrameDecimatorOptions {
  // Gradient energy: the one measure that reuses the frame's shared derivatives.
  SharpnessMeasure sharpness_measure = SharpnessMeasure::kGradientEnergy;
  double blur_ratio = 0.5;      // (0, 1]
  int sharpness_window = 15;    // frames in the running median, >= 1
  int min_history = 3;          // frames needed before a frame may be judged blurred, in [1, window]
  double min_motion_px = 1.0;   // >= 0
  double max_static_mad = 1.5;  // grey levels, >= 0
  SharpnessOptions sharpness;   // only the chosen measure is computed
  DisparityEstimatorOptions disparity;
  ShotBoundaryDetectorOptions shot_boundary;
  absl::Status Check() const;  // nested fields prefixed "sharpness.", "disparity.", "shot_boundary."
};

// The measurements one decision is taken from (the pipeline may supply its own).
struct FrameMeasurements {
  double sharpness = 0.0;
  bool has_shift = false;  // false for the first frame
  ImageShift shift_from_last_kept;
  ShotBoundaryReport shot;
};

struct FrameDecimationReport {
  FrameDecision decision = FrameDecision::kKeep;
  FrameReason reason = FrameReason::kOrdinary;
  std::string text;  // human-readable, with the numbers that decided
  FrameMeasurements measurements;
  double median_sharpness = 0.0;  // of the history before this frame; 0 while too short
  int64_t micros = 0;             // measurements and decision

  bool kept() const { return decision == FrameDecision::kKeep; }
};

// Not thread-safe; one per camera stream.
class FrameDecimator {
 public:
  // CHECK-fails on options that do not pass Check(); use Create() on client options.
  explicit FrameDecimator(const FrameDecimatorOptions& options);
  static absl::StatusOr<FrameDecimator> Create(const FrameDecimatorOptions& options);

  // Measures `gray` (CV_8UC1, the size of earlier frames) and decides. Stand-alone: a
  // gradient-based measure takes the derivatives itself.
  absl::StatusOr<FrameDecimationReport> Process(const cv::Mat& gray);

  // The same for the frame `frame.gray` whose shared derivatives `frame` are: the gradient energy
  // reads them (the other measures, DiEst and ShoBouD read the grey frame). The decision equals
  // Process(frame.gray)'s for derivatives of FrameDerivativesOptions' defaults.
  absl::StatusOr<FrameDecimationReport> Process(const FrameDerivatives& frame);

  // Decides from measurements taken elsewhere; `gray` becomes the last kept frame if kept
  // (may be empty when the caller measures disparity itself).
  FrameDecimationReport Decide(const FrameMeasurements& measurements, const cv::Mat& gray);

  void Reset();
  const FrameDecimatorOptions& options() const { return options_; }

 private:
  // `frame`: the shared derivatives of `gray`, or null to measure `gray` alone.
  absl::StatusOr<FrameDecimationReport> Measure(const cv::Mat& gray, const FrameDerivatives* frame);
  double MedianSharpness() const;

  FrameDecimatorOptions options_;
  ShotBoundaryDetector shot_detector_;
  std::deque<double> sharpness_history_;
  cv::Mat last_kept_;
  bool seen_first_ = false;
};

}  // namespace marrt
