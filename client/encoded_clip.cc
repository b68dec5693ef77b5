#include "client/encoded_clip.h"

#include "absl/strings/str_cat.h"
#include "server/core/util/status_macros.h"

namespace marrt::client {

absl::StatusOr<std::shared_ptr<const EncodedClip>> EncodedClip::Encode(FrameSource* source, int max_frames,
                                                                       const FrameEncoderOptions& encoder,
                                                                       std::optional<CameraIntrinsics> camera) {
  if (source->live()) {
    return absl::InvalidArgumentError(
        absl::StrCat(source->description(), " is live: a clip is encoded from a finite source"));
  }
  if (max_frames < 2) return absl::InvalidArgumentError("a clip needs at least two frames");
  auto clip = std::make_shared<EncodedClip>();
  if (!camera) camera = source->intrinsics();
  if (!camera) {
    return absl::InvalidArgumentError(
        absl::StrCat(source->description(), " has no camera of its own: give the intrinsics"));
  }
  const std::optional<Trajectory> truth = source->ground_truth();
  while (clip->size() < max_frames) {
    MARRT_ASSIGN_OR_RETURN(std::optional<SourceFrame> next, source->Next());
    if (!next) break;
    auto frame = std::make_shared<v1::Frame>();
    MARRT_RETURN_IF_ERROR(EncodeFrame(next->image, encoder, frame.get()));
    if (next->image.cols != camera->width || next->image.rows != camera->height) {
      return absl::InvalidArgumentError(absl::StrCat("frame ", next->index, " is ", next->image.cols, "x",
                                                     next->image.rows, ", the camera ", camera->width, "x",
                                                     camera->height));
    }
    clip->frames_.push_back(std::move(frame));
  }
  if (clip->size() < 2)
    return absl::InvalidArgumentError(absl::StrCat(source->description(), ": fewer than two frames"));
  if (truth && truth->size() >= clip->frames_.size()) {
    for (size_t i = 0; i < clip->frames_.size(); ++i) clip->poses_.push_back((*truth)[i].world_from_cam);
  }
  clip->camera_ = *camera;
  return std::shared_ptr<const EncodedClip>(std::move(clip));
}

double EncodedClip::mean_bytes() const {
  double total = 0.0;
  for (const auto& f : frames_) total += static_cast<double>(f->encoded().data().size() + f->raw().data().size());
  return frames_.empty() ? 0.0 : total / static_cast<double>(frames_.size());
}

int EncodedClip::ClipIndex(int index) const {
  const int n = size();
  const int period = 2 * (n - 1);
  const int phase = index % period;
  return phase < n ? phase : period - phase;
}

std::optional<StampedPose> EncodedClip::GroundTruth(int index, double fps) const {
  if (poses_.empty()) return std::nullopt;
  return StampedPose{index / fps, poses_[ClipIndex(index)]};
}

absl::StatusOr<std::optional<SourceFrame>> ClipSource::Next() {
  if (next_ >= frames_) return std::optional<SourceFrame>();
  SourceFrame frame;
  frame.index = next_++;
  frame.timestamp_s = frame.index / fps_;
  frame.encoded = clip_->frame(clip_->ClipIndex(frame.index));
  return std::optional<SourceFrame>(std::move(frame));
}

std::string ClipSource::description() const {
  return absl::StrCat("clip of ", clip_->size(), " encoded frames, ", frames_, " sent forth and back");
}

std::optional<Trajectory> ClipSource::ground_truth() const {
  if (!clip_->has_ground_truth()) return std::nullopt;
  Trajectory path;
  path.reserve(frames_);
  for (int i = 0; i < frames_; ++i) path.push_back(*clip_->GroundTruth(i, fps_));
  return path;
}

}  // namespace marrt::client
