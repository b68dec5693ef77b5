#include "tools/eval/video_sequence.h"

#include <cmath>

#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"

namespace marrt::eval {

CameraIntrinsics NominalIntrinsics(int width, int height, double horizontal_fov_deg) {
  CameraIntrinsics k;
  k.width = width;
  k.height = height;
  k.fx = k.fy = 0.5 * width / std::tan(0.5 * horizontal_fov_deg * M_PI / 180.0);
  k.cx = 0.5 * (width - 1);
  k.cy = 0.5 * (height - 1);
  return k;
}

absl::StatusOr<std::unique_ptr<VideoSequence>> VideoSequence::Open(const std::string& path, double horizontal_fov_deg) {
  std::unique_ptr<VideoSequence> video(new VideoSequence());
  video->path_ = path;
  if (!video->capture_.open(path)) return absl::NotFoundError(absl::StrCat("cannot open video '", path, "'"));
  const int width = static_cast<int>(video->capture_.get(cv::CAP_PROP_FRAME_WIDTH));
  const int height = static_cast<int>(video->capture_.get(cv::CAP_PROP_FRAME_HEIGHT));
  if (width <= 0 || height <= 0) return absl::NotFoundError(absl::StrCat(path, ": no frame size in the container"));
  video->frames_ = static_cast<int>(video->capture_.get(cv::CAP_PROP_FRAME_COUNT));
  const double fps = video->capture_.get(cv::CAP_PROP_FPS);
  if (std::isfinite(fps) && fps > 0.0) video->fps_ = fps;
  video->intrinsics_ = NominalIntrinsics(width, height, horizontal_fov_deg);
  return video;
}

absl::StatusOr<cv::Mat> VideoSequence::Next() {
  cv::Mat frame;
  if (!capture_.read(frame) || frame.empty()) {
    return absl::OutOfRangeError(absl::StrCat(path_, ": end of the stream after ", read_, " frames"));
  }
  ++read_;
  if (frame.channels() == 1) return frame;
  cv::Mat gray;
  cv::cvtColor(frame, gray, frame.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  return gray;
}

}  // namespace marrt::eval
