#include "client/frame_source.h"

#include <algorithm>
#include <filesystem>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "media/gst_source.h"
#include "media/source_uri.h"
#include "server/core/util/timing.h"
#include "tools/synth/synthetic_sequence.h"

namespace marrt::client {
namespace {

namespace fs = std::filesystem;

bool IsImageFile(const fs::path& p) {
  const std::string ext = absl::AsciiStrToLower(p.extension().string());
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".pgm" || ext == ".ppm" || ext == ".bmp" ||
         ext == ".tif" || ext == ".tiff";
}

class ImageFolderSource final : public FrameSource {
 public:
  ImageFolderSource(std::string dir, std::vector<fs::path> files) : dir_(std::move(dir)), files_(std::move(files)) {}

  absl::StatusOr<std::optional<SourceFrame>> Next() override {
    if (next_ >= files_.size()) return std::optional<SourceFrame>();
    const fs::path& path = files_[next_];
    SourceFrame frame;
    frame.index = static_cast<int>(next_++);
    frame.image = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
    if (frame.image.empty()) return absl::DataLossError(absl::StrCat("cannot decode image '", path.string(), "'"));
    if (frame.image.depth() != CV_8U) frame.image.convertTo(frame.image, CV_8U, 1.0 / 257.0);
    if (frame.image.channels() == 4) cv::cvtColor(frame.image, frame.image, cv::COLOR_BGRA2BGR);
    return std::optional<SourceFrame>(std::move(frame));
  }
  int size_hint() const override { return static_cast<int>(files_.size()); }
  std::string description() const override { return absl::StrCat("folder ", dir_, " (", files_.size(), " images)"); }

 private:
  std::string dir_;
  std::vector<fs::path> files_;
  size_t next_ = 0;
};

class VideoFileSource final : public FrameSource {
 public:
  VideoFileSource(std::string path, std::unique_ptr<cv::VideoCapture> capture)
      : path_(std::move(path)), capture_(std::move(capture)) {}

  absl::StatusOr<std::optional<SourceFrame>> Next() override {
    SourceFrame frame;
    if (!capture_->read(frame.image) || frame.image.empty()) return std::optional<SourceFrame>();
    frame.index = index_++;
    const double ms = capture_->get(cv::CAP_PROP_POS_MSEC);
    if (ms > 0.0 || frame.index == 0) frame.timestamp_s = ms / 1000.0;
    return std::optional<SourceFrame>(std::move(frame));
  }
  int size_hint() const override { return std::max(0, static_cast<int>(capture_->get(cv::CAP_PROP_FRAME_COUNT))); }
  std::string description() const override { return absl::StrCat("video ", path_); }

 private:
  std::string path_;
  std::unique_ptr<cv::VideoCapture> capture_;
  int index_ = 0;
};

// A GStreamer source opened by the server's ingest library; BGR frames with their capture times
// (see CapturedFrame::timestamp_s).
class GstCaptureSource final : public FrameSource {
 public:
  GstCaptureSource(std::unique_ptr<GstFrameSource> source, double timeout_s)
      : source_(std::move(source)), timeout_s_(timeout_s) {}

  absl::StatusOr<std::optional<SourceFrame>> Next() override {
    const Stopwatch waited;
    while (true) {
      // Short slices: a live source that is reconnecting answers DeadlineExceeded meanwhile.
      const double left = timeout_s_ - waited.ElapsedSeconds();
      absl::StatusOr<std::optional<CapturedFrame>> captured = source_->Next(std::clamp(left, 0.0, 0.5));
      if (!captured.ok()) {
        if (!absl::IsDeadlineExceeded(captured.status())) return captured.status();  // names the URI
        if (waited.ElapsedSeconds() < timeout_s_) continue;
        return absl::DeadlineExceededError(
            absl::StrCat("--source ", source_->uri().uri, ": no frame within ", timeout_s_, " s"));
      }
      if (!captured->has_value()) return std::optional<SourceFrame>();
      SourceFrame frame;
      frame.index = static_cast<int>((*captured)->index);
      frame.timestamp_s = (*captured)->timestamp_s;
      frame.image = std::move((*captured)->image);
      return std::optional<SourceFrame>(std::move(frame));
    }
  }
  int size_hint() const override { return 0; }
  bool live() const override { return source_->stats().live; }
  std::string description() const override {
    return absl::StrCat("GStreamer ", source_->uri().uri, live() ? " (live: newest frame wins)" : "");
  }

 private:
  std::unique_ptr<GstFrameSource> source_;
  double timeout_s_;
};

class SyntheticSource final : public FrameSource {
 public:
  SyntheticSource(std::string scenario, std::unique_ptr<synth::SyntheticSequence> sequence)
      : scenario_(std::move(scenario)), sequence_(std::move(sequence)) {}

  absl::StatusOr<std::optional<SourceFrame>> Next() override {
    if (next_ >= sequence_->num_frames()) return std::optional<SourceFrame>();
    absl::StatusOr<synth::SynthFrame> rendered = sequence_->Render(next_++);
    if (!rendered.ok()) return rendered.status();
    SourceFrame frame;
    frame.index = rendered->index;
    frame.timestamp_s = rendered->timestamp_s;
    frame.image = std::move(rendered->image);
    return std::optional<SourceFrame>(std::move(frame));
  }
  int size_hint() const override { return sequence_->num_frames(); }
  std::string description() const override {
    return absl::StrCat("synthetic ", scenario_, " (", sequence_->num_frames(), " frames, rendered with EGL)");
  }
  std::optional<CameraIntrinsics> intrinsics() const override { return sequence_->intrinsics(); }
  std::optional<Trajectory> ground_truth() const override { return sequence_->GroundTruth(); }

 private:
  std::string scenario_;
  std::unique_ptr<synth::SyntheticSequence> sequence_;
  int next_ = 0;
};

// Caps a source at `max_frames`.
class LimitedSource final : public FrameSource {
 public:
  LimitedSource(std::unique_ptr<FrameSource> inner, int max_frames) : inner_(std::move(inner)), max_(max_frames) {}
  absl::StatusOr<std::optional<SourceFrame>> Next() override {
    if (taken_ >= max_) return std::optional<SourceFrame>();
    ++taken_;
    return inner_->Next();
  }
  int size_hint() const override {
    const int n = inner_->size_hint();
    return n > 0 ? std::min(n, max_) : max_;
  }
  bool live() const override { return inner_->live(); }
  std::string description() const override { return absl::StrCat(inner_->description(), ", first ", max_); }
  std::optional<CameraIntrinsics> intrinsics() const override { return inner_->intrinsics(); }
  std::optional<Trajectory> ground_truth() const override {
    auto gt = inner_->ground_truth();
    if (gt && static_cast<int>(gt->size()) > max_) gt->resize(max_);
    return gt;
  }

 private:
  std::unique_ptr<FrameSource> inner_;
  int max_;
  int taken_ = 0;
};

absl::StatusOr<std::unique_ptr<FrameSource>> OpenUnlimited(const std::string& spec, const SourceOptions& options) {
  if (HasSourceUriScheme(spec)) {
    if (!(options.capture_timeout_s > 0.0 && options.capture_timeout_s <= 3600.0)) {
      return absl::InvalidArgumentError("capture timeout must lie in (0, 3600] s");
    }
    marrt::SourceOptions capture;
    capture.target = DecodeTarget::kBgr;
    capture.first_frame_timeout_s = options.capture_timeout_s;
    // Errors name the URI ("source 'v4l2:///dev/video9': ...").
    absl::StatusOr<std::unique_ptr<GstFrameSource>> source = GstFrameSource::Open(spec, capture);
    if (!source.ok()) return source.status();
    return std::unique_ptr<FrameSource>(new GstCaptureSource(std::move(*source), options.capture_timeout_s));
  }
  if (absl::StartsWith(spec, "synthetic:")) {
    synth::SynthOptions so;
    so.scenario = spec.substr(std::string("synthetic:").size());
    so.frames = options.frames;
    so.width = options.width;
    so.height = options.height;
    so.seed = options.seed;
    so.noise_sigma = options.noise_sigma;
    so.fps = options.fps;
    absl::StatusOr<std::unique_ptr<synth::SyntheticSequence>> seq = synth::SyntheticSequence::Create(so);
    if (!seq.ok()) return absl::InvalidArgumentError(absl::StrCat("--source ", spec, ": ", seq.status().message()));
    return std::unique_ptr<FrameSource>(new SyntheticSource(so.scenario, std::move(*seq)));
  }
  std::error_code ec;
  if (fs::is_directory(spec, ec)) {
    std::vector<fs::path> files;
    for (const auto& entry : fs::directory_iterator(spec, ec)) {
      if (entry.is_regular_file() && IsImageFile(entry.path())) files.push_back(entry.path());
    }
    std::sort(files.begin(), files.end());
    if (files.empty()) return absl::NotFoundError(absl::StrCat("--source ", spec, ": the folder holds no images"));
    return std::unique_ptr<FrameSource>(new ImageFolderSource(spec, std::move(files)));
  }
  if (fs::is_regular_file(spec, ec)) {
    auto capture = std::make_unique<cv::VideoCapture>();
    try {
      capture->open(spec);
    } catch (const cv::Exception& e) {
      return absl::InvalidArgumentError(absl::StrCat("--source ", spec, ": ", e.what()));
    }
    if (!capture->isOpened())
      return absl::InvalidArgumentError(absl::StrCat("--source ", spec, ": cannot open as a video"));
    return std::unique_ptr<FrameSource>(new VideoFileSource(spec, std::move(capture)));
  }
  return absl::NotFoundError(
      absl::StrCat("--source ", spec,
                   ": no such folder or file (or use synthetic:orbit|handheld|forward|rotation|drive|loop, "
                   "or a source URI: v4l2:///dev/videoN, "
                   "rtsp://..., file:///..., http(s)://..., testsrc:[k=v,...], gst:PIPELINE)"));
}

}  // namespace

absl::StatusOr<std::unique_ptr<FrameSource>> OpenFrameSource(const std::string& spec, const SourceOptions& options) {
  absl::StatusOr<std::unique_ptr<FrameSource>> source = OpenUnlimited(spec, options);
  if (!source.ok() || options.max_frames <= 0) return source;
  return std::unique_ptr<FrameSource>(new LimitedSource(std::move(*source), options.max_frames));
}

}  // namespace marrt::client
