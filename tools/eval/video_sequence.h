// Loader of a video file without ground truth for the real-data harness (../shared/data/video/
// vtest.avi: a static camera watching people walk). Frames are decoded in order with OpenCV's
// videoio and converted to grey. No calibration ships with such clips, so the camera is a
// nominal pinhole: fx = fy from a horizontal field of view (60 degrees unless told),
// cx = (width - 1) / 2, cy = (height - 1) / 2, no distortion. For a static camera the exact focal
// length does not matter: any reported motion is wrong whatever K is.
#pragma once

#include <memory>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include "absl/status/statusor.h"
#include "server/core/camera/camera_intrinsics.h"

namespace marrt::eval {

// The nominal camera of a width x height image with this horizontal field of view.
CameraIntrinsics NominalIntrinsics(int width, int height, double horizontal_fov_deg);

class VideoSequence {
 public:
  // NotFound when the file cannot be opened or decoded.
  static absl::StatusOr<std::unique_ptr<VideoSequence>> Open(const std::string& path, double horizontal_fov_deg = 60.0);

  const CameraIntrinsics& intrinsics() const { return intrinsics_; }
  int num_frames() const { return frames_; }  // as the container reports it
  double fps() const { return fps_; }         // as the container reports it (25 when it says nothing)

  // The next frame in grey; OutOfRange at the end of the stream.
  absl::StatusOr<cv::Mat> Next();

 private:
  VideoSequence() = default;

  std::string path_;
  cv::VideoCapture capture_;
  CameraIntrinsics intrinsics_;
  int frames_ = 0;
  double fps_ = 25.0;
  int read_ = 0;
};

}  // namespace marrt::eval
