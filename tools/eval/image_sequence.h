// A recorded or rendered image sequence as the real-data harness (real_data_test.cc) reads it:
// the camera, one image file per frame in order, and the ground truth of every frame already in
// the project's one convention (world_from_cam, timestamps index / fps). Each data set's loader
// converts its own convention at this edge and fills one (kitti_sequence.h, visp_sequence.h);
// frames are decoded on demand, so a long sequence never sits in memory. Thesis 5.3: the
// real-footage side of the tracker's evaluation.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "absl/status/statusor.h"
#include "server/core/camera/camera_intrinsics.h"
#include "server/core/util/trajectory_io.h"

namespace marrt::eval {

struct ImageSequence {
  std::string name;
  CameraIntrinsics intrinsics;  // pinhole; no distortion unless the set says so
  double fps = 0.0;             // nominal: ground-truth and estimate timestamps are index / fps
  std::vector<std::string> image_paths;
  Trajectory ground_truth;  // one per image, same order; empty when the set has none

  int num_frames() const { return static_cast<int>(image_paths.size()); }
  double Timestamp(int index) const { return index / fps; }
};

// Frame `index` decoded to 8-bit grey (colour images converted); NotFound when it cannot be
// read, InvalidArgument when its size is not the camera's.
absl::StatusOr<cv::Mat> ReadGrayFrame(const ImageSequence& sequence, int index);

// The regular files in `dir` whose name ends with `suffix` (".png"), sorted by name;
// NotFound when `dir` is missing or holds none.
absl::StatusOr<std::vector<std::string>> ListFilesWithSuffix(const std::string& dir, const std::string& suffix);

// The last run of digits in a file name's stem ("Image_0012.png" -> 12), or -1 when it has none.
int TrailingNumber(const std::string& path);

}  // namespace marrt::eval
