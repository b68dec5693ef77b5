// The Pre-processor stage of a session (thesis 4.2, composed): deinterlacing of interlaced frames
// (ViDein), whole-frame undistortion (RaR, thesis 4.1.3, with camera/frame_rectifier.h: maps
// built once per session), histogram equalisation (HEqual), the frame's derivatives (ICon +
// IGraC, thesis 4.2.5–4.2.6: FrameDerivatives, computed once here, on the converted frame, and
// shared by everything after: ShaCal's measure in FraDe, the Tracker's KLT pyramid and its
// Shi-Tomasi corners), and the keep-or-drop decision (FraDe: sharpness from ShaCal, motion from
// DiEst, cuts from ShoBouD). ViDein, RaR, HEqual and FraDe are switched on per session; each
// part is timed per frame (stages videin, rar, hequal, igrac, frade / shobou).
// Complexity: O(w·h) per enabled part; igrac t = k_ICon · W_ICon · P + k_IGraC · W_IGraC · P.
#pragma once

#include <optional>
#include <string>

#include <opencv2/core.hpp>

#include "absl/status/statusor.h"
#include "server/core/camera/camera_intrinsics.h"
#include "server/core/camera/frame_rectifier.h"
#include "server/core/preprocess/deinterlacer.h"
#include "server/core/preprocess/frame_decimator.h"
#include "server/core/preprocess/gradient_calculator.h"
#include "server/core/preprocess/histogram_equalizer.h"
#include "server/core/preprocess/shot_boundary_detector.h"
#include "server/core/util/timing.h"

namespace marrt {

struct FramePreprocessorOptions {
  // RaR, whole-frame form: undistort every frame before the later stages, so tracking runs on
  // pinhole images (output_camera() has no distortion). Off: the frames keep their distortion
  // and the tracker undistorts only its feature points (O(n) instead of O(w·h)). A camera
  // without distortion has nothing to undo: no stage runs.
  bool undistort_frames = false;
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
  // ICon + IGraC of every frame, shared with FraDe and the Tracker. The KLT pyramid takes them as
  // its level 0, so the operator must stay Scharr; the margin covers KLT windows up to this size
  // without a copy (larger windows still work, through one).
  FrameDerivativesOptions derivatives = [] {
    FrameDerivativesOptions o;
    o.margin_px = 31;
    return o;
  }();
  absl::Status Check() const;
};

enum class DropCause { kNone, kBlurred, kNoMotion };

struct PreprocessedFrame {
  cv::Mat gray;
  FrameDerivatives derivatives;  // of `gray`
  DropCause drop = DropCause::kNone;
  bool shot_boundary = false;
  std::string note;  // the decimator's reason, with its numbers
};

class FramePreprocessor {
 public:
  // `camera`: the session's camera, whose frames Process() receives.
  static absl::StatusOr<FramePreprocessor> Create(const FramePreprocessorOptions& options,
                                                  const CameraIntrinsics& camera);

  // `gray`: CV_8UC1 of the camera's size. Adds the stages it runs to `timings` (videin, rar,
  // hequal, igrac, frade / shobou).
  absl::StatusOr<PreprocessedFrame> Process(const cv::Mat& gray, bool interlaced, StageTimings* timings);

  // The camera of the frames Process() returns: the session's camera, or its pinhole
  // (zero-distortion, same K) version when the frames are undistorted whole.
  const CameraIntrinsics& output_camera() const { return output_camera_; }

  void Reset();

 private:
  FramePreprocessor(const FramePreprocessorOptions& options, const CameraIntrinsics& camera,
                    std::optional<FrameRectifier> rectifier);

  FramePreprocessorOptions options_;
  CameraIntrinsics output_camera_;
  std::optional<FrameRectifier> rectifier_;  // set when undistorting a distorted camera's frames
  std::optional<HistogramEqualizer> equalizer_;
  std::optional<FrameDecimator> decimator_;
  std::optional<ShotBoundaryDetector> shot_detector_;
};

}  // namespace marrt
