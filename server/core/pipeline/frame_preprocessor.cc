#include "server/core/pipeline/frame_preprocessor.h"

#include "server/core/util/field_error.h"
#include "server/core/util/status_macros.h"

namespace marrt {
absl::Status FramePreprocessorOptions::Check() const {
  MARRT_RETURN_IF_ERROR(PrefixField(deinterlacer.Check(), "preprocess.deinterlacer"));
  MARRT_RETURN_IF_ERROR(PrefixField(equalizer.Check(), "preprocess.equalizer"));
  MARRT_RETURN_IF_ERROR(PrefixField(decimator.Check(), "preprocess.decimator"));
  MARRT_RETURN_IF_ERROR(PrefixField(shot_boundary.Check(), "preprocess.shot_boundary"));
  MARRT_RETURN_IF_ERROR(PrefixField(derivatives.Check(), "preprocess.derivatives"));
  if (derivatives.gradient.op != GradientOperator::kScharr) {
    return InvalidField("preprocess.derivatives.gradient.op", "must be scharr: the KLT pyramid's level 0 uses them");
  }
  return absl::OkStatus();
}

absl::StatusOr<FramePreprocessor> FramePreprocessor::Create(const FramePreprocessorOptions& options,
                                                            const CameraIntrinsics& camera) {
  MARRT_RETURN_IF_ERROR(options.Check());
  MARRT_RETURN_IF_ERROR(camera.Check());
  std::optional<FrameRectifier> rectifier;
  // The maps are built here, once per session; Process() only remaps.
  if (options.undistort_frames && camera.HasDistortion()) {
    MARRT_ASSIGN_OR_RETURN(rectifier, FrameRectifier::Create(camera));
  }
  return FramePreprocessor(options, camera, std::move(rectifier));
}

FramePreprocessor::FramePreprocessor(const FramePreprocessorOptions& options, const CameraIntrinsics& camera,
                                     std::optional<FrameRectifier> rectifier)
    : options_(options),
      output_camera_(rectifier ? rectifier->rectified_intrinsics() : camera),
      rectifier_(std::move(rectifier)) {
  if (options_.equalizer.method != EqualizationMethod::kNone) equalizer_.emplace(options_.equalizer);
  if (options_.decimate) {
    decimator_.emplace(options_.decimator);
  } else if (options_.detect_shot_boundaries) {
    shot_detector_.emplace(options_.shot_boundary);
  }
}

void FramePreprocessor::Reset() {
  if (decimator_) decimator_->Reset();
  if (shot_detector_) shot_detector_->Reset();
}

absl::StatusOr<PreprocessedFrame> FramePreprocessor::Process(const cv::Mat& gray, bool interlaced,
                                                             StageTimings* timings) {
  PreprocessedFrame out;
  out.gray = gray;
  if (interlaced) {
    ScopedStageTimer t(timings, "videin");
    MARRT_ASSIGN_OR_RETURN(DeinterlaceResult d, Deinterlace(out.gray, options_.deinterlacer));
    out.gray = std::move(d.image);
  }
  // After ViDein (fields are rows of the distorted frame), before everything that looks at pixels.
  if (rectifier_) {
    ScopedStageTimer t(timings, "rar");
    MARRT_ASSIGN_OR_RETURN(out.gray, rectifier_->Undistort(out.gray));
  }
  if (equalizer_) {
    ScopedStageTimer t(timings, "hequal");
    MARRT_ASSIGN_OR_RETURN(EqualizedImage e, equalizer_->Apply(out.gray));
    out.gray = std::move(e.image);
  }
  // Once per frame, on the frame as every later stage sees it.
  {
    ScopedStageTimer t(timings, "igrac");
    MARRT_ASSIGN_OR_RETURN(out.derivatives, ComputeFrameDerivatives(out.gray, options_.derivatives));
  }
  if (decimator_) {
    ScopedStageTimer t(timings, "frade");
    MARRT_ASSIGN_OR_RETURN(const FrameDecimationReport d, decimator_->Process(out.derivatives));
    out.note = d.text;
    out.shot_boundary = d.reason == FrameReason::kShotBoundary;
    if (d.reason == FrameReason::kBlurred) out.drop = DropCause::kBlurred;
    if (d.reason == FrameReason::kNoMotion) out.drop = DropCause::kNoMotion;
  } else if (shot_detector_) {
    ScopedStageTimer t(timings, "shobou");
    MARRT_ASSIGN_OR_RETURN(const ShotBoundaryReport s, shot_detector_->Process(out.gray));
    out.shot_boundary = s.cut;
  }
  return out;
}

}  // namespace marrt
