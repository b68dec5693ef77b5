// The Pre-processor stage of a session (thesis 4.2, composed): deinterlacing of interlaced frames
// (ViDein), histogram equalisation (HEqual), and the keep-or-drop decision (FraDe: sharpness
// from ShaCal, motion from DiEst, cuts from ShoBouD). Each part is switched on per session; each
// is timed per frame. Complexity: O(w·h) per enabled part.
#pragma once

#include <optional>
#include <string>

#include <opencv2/core.hpp>

#include "absl/status/statusor.h"
#include "server/core/preprocess/deinterlacer.h"
#include "server/core/preprocess/frame_decimator.h"
#include "server/core/preprocess/histogram_equalizer.h"
#include "server/core/preprocess/shot_boundary_detector.h"
#include "server/core/util/timing.h"

namespace marrt {

struct FramePreprocessorOptions {
  // Applied to frames flagged interlaced.
  DeinterlacerOptions deinterlacer;
  // kNone, kGlobal or kClahe.
  HistogramEqualizerOptions equalizer = [] {
    HistogramEqualizerOptions o;
    o.method = EqualizationMethod::kNone;
    return o;
  }();
  // FraDe: drop blurred frames and frames without motion (and detect cuts).
  bool decimate = false;
  FrameDecimatorOptions decimator;
  // ShoBouD alone, when not decimating.
  bool detect_shot_boundaries = false;
  ShotBoundaryDetectorOptions shot_boundary;
  absl::Status Check() const;
};

enum class DropCause { kNone, kBlurred, kNoMotion };

struct PreprocessedFrame {
  cv::Mat gray;
  DropCause drop = DropCause::kNone;
  bool shot_boundary = false;
  std::string note;  // the decimator's reason, with its numbers
};

class FramePreprocessor {
 public:
  static absl::StatusOr<FramePreprocessor> Create(const FramePreprocessorOptions& options);

  // `gray`: CV_8UC1. Adds the stages it runs to `timings` (videin, hequal, frade / shobou).
  absl::StatusOr<PreprocessedFrame> Process(const cv::Mat& gray, bool interlaced, StageTimings* timings);

  void Reset();

 private:
  explicit FramePreprocessor(const FramePreprocessorOptions& options);

  FramePreprocessorOptions options_;
  std::optional<HistogramEqualizer> equalizer_;
  std::optional<FrameDecimator> decimator_;
  std::optional<ShotBoundaryDetector> shot_detector_;
};

}  // namespace marrt
