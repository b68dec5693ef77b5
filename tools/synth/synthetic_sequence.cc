#include "tools/synth/synthetic_sequence.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "server/core/util/field_error.h"
#include "server/core/util/status_macros.h"
#include "tools/synth/image_degradation.h"
#include "tools/synth/splitmix64.h"

namespace marrt::synth {
namespace {

constexpr int kMinSize = 16;
constexpr int kMaxSize = 4096;
constexpr int kMaxFrames = 1000000;
constexpr double kHorizontalFovDeg = 60.0;

absl::Status NonNegativeFinite(const char* field, double value) {
  if (!std::isfinite(value) || value < 0.0)
    return InvalidField(field, absl::StrCat("must be finite and >= 0, got ", value));
  return absl::OkStatus();
}

}  // namespace

absl::Status SynthOptions::Check() const {
  MARRT_RETURN_IF_ERROR(ParseScenario(scenario).status());
  if (frames < 1 || frames > kMaxFrames) {
    return InvalidField("frames", absl::StrCat("must be in [1, ", kMaxFrames, "], got ", frames));
  }
  if (width < kMinSize || width > kMaxSize) {
    return InvalidField("width", absl::StrCat("must be in [", kMinSize, ", ", kMaxSize, "], got ", width));
  }
  if (height < kMinSize || height > kMaxSize) {
    return InvalidField("height", absl::StrCat("must be in [", kMinSize, ", ", kMaxSize, "], got ", height));
  }
  MARRT_RETURN_IF_ERROR(NonNegativeFinite("noise_sigma", noise_sigma));
  MARRT_RETURN_IF_ERROR(NonNegativeFinite("blur_sigma", blur_sigma));
  if (!std::isfinite(fps) || fps <= 0.0) return InvalidField("fps", absl::StrCat("must be positive, got ", fps));
  MARRT_RETURN_IF_ERROR(shutter.Check());
  if (!(exposure_swing >= 0.0 && exposure_swing <= 4.0)) {
    return InvalidField("exposure_swing", absl::StrCat("must lie in [0, 4], got ", exposure_swing));
  }
  GlRenderOptions render;
  render.supersample = supersample;
  return render.Check();  // "supersample: must be odd ..."
}

void ApplyFootageDegradations(SynthOptions* options) {
  options->shutter.exposure = 0.5;
  options->shutter.readout = 0.7;
  options->exposure_swing = 0.25;
  options->noise_sigma = 2.0;
}

CameraIntrinsics SynthIntrinsics(int width, int height) {
  CameraIntrinsics k;
  k.width = width;
  k.height = height;
  k.fx = k.fy = 0.5 * width / std::tan(0.5 * kHorizontalFovDeg * 3.14159265358979323846 / 180.0);
  k.cx = 0.5 * width;
  k.cy = 0.5 * height;
  return k;
}

absl::StatusOr<std::unique_ptr<SyntheticSequence>> SyntheticSequence::Create(const SynthOptions& options) {
  MARRT_RETURN_IF_ERROR(options.Check());
  std::unique_ptr<SyntheticSequence> seq(new SyntheticSequence());
  seq->options_ = options;
  MARRT_ASSIGN_OR_RETURN(seq->scenario_, ParseScenario(options.scenario));
  seq->intrinsics_ = SynthIntrinsics(options.width, options.height);
  // The camera the footage is read by: its rows take `readout` of the frame interval.
  seq->intrinsics_.readout_s = options.shutter.readout / options.fps;
  seq->scene_ = BuildScenarioScene(seq->scenario_, options.seed);
  seq->ground_truth_.reserve(options.frames);
  for (int i = 0; i < options.frames; ++i) {
    seq->ground_truth_.push_back(
        {i / options.fps, ScenarioWorldFromCam(seq->scenario_, seq->scene_, options.seed, i, options.frames)});
  }
  GlRenderOptions render;
  render.supersample = options.shutter.active() ? 1 : options.supersample;
  if (options.shutter.active()) seq->shutter_ = PlanShutter(options.shutter, options.height);
  MARRT_ASSIGN_OR_RETURN(seq->renderer_, GlSceneRenderer::Create(seq->scene_, seq->intrinsics_, render));
  for (SceneQuad& q : seq->scene_.quads) q.texture.release();  // the GL copy is all that is needed now
  return seq;
}

absl::StatusOr<SynthFrame> SyntheticSequence::Render(int index) {
  if (index < 0 || index >= options_.frames) {
    return absl::OutOfRangeError(absl::StrCat("frame index ", index, " outside [0, ", options_.frames, ")"));
  }
  SynthFrame frame;
  frame.index = index;
  frame.timestamp_s = ground_truth_[index].timestamp_s;
  frame.world_from_cam = ground_truth_[index].world_from_cam;
  MARRT_ASSIGN_OR_RETURN(RenderedView view, renderer_->Render(frame.world_from_cam));
  if (shutter_) {
    std::vector<cv::Mat> renders;
    const size_t middle = shutter_->offsets.size() / 2;  // at the frame's time: the render above
    for (size_t m = 0; m < shutter_->offsets.size(); ++m) {
      if (m == middle) {
        renders.push_back(view.bgr);
        continue;
      }
      const Rigid3d at =
          ScenarioWorldFromCamAt(scenario_, scene_, options_.seed, index + shutter_->offsets[m], options_.frames);
      MARRT_ASSIGN_OR_RETURN(RenderedView sample, renderer_->Render(at));
      renders.push_back(std::move(sample.bgr));
    }
    view.bgr = ComposeShutter(renders, *shutter_);
  }
  frame.image = DegradeImage(view.bgr, options_.blur_sigma, options_.noise_sigma,
                             MixSeed(MixSeed(options_.seed, 0x6E6F697365ull), static_cast<uint64_t>(index)),
                             ExposureGain(options_.seed, index, options_.exposure_swing));
  frame.depth_m = std::move(view.depth_m);
  return frame;
}

Trajectory SyntheticSequence::GroundTruth() const { return ground_truth_; }

}  // namespace marrt::synth
