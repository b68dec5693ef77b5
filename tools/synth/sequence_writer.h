// Writes a SyntheticSequence to disk in the layout marrt's tools read:
//   DIR/images/NNNNNN.png   8-bit BGR, six digits from 000000
//   DIR/depth/NNNNNN.png    16-bit grey, depth along the optical axis in MILLIMETRES (rounded),
//                           0 = no surface, saturating at 65535 (65.5 m)
//   DIR/groundtruth.tum     TUM `t tx ty tz qx qy qz qw`, world_from_cam, t = index / fps
//   DIR/calibration.yaml    OpenCV calibration YAML (server/core/camera/calibration_io.h)
#pragma once

#include <functional>
#include <string>

#include <opencv2/core.hpp>

#include "absl/status/status.h"
#include "tools/synth/synthetic_sequence.h"

namespace marrt::synth {

// CV_32F metres -> CV_16U millimetres as stored in DIR/depth.
cv::Mat DepthToMillimetres(const cv::Mat& depth_m);

// "000042.png".
std::string FrameFileName(int index);

// Renders and writes every frame; `progress(done, total)` after each one if set. Creates DIR
// and its subfolders; errors name the path.
absl::Status WriteSequence(SyntheticSequence& sequence, const std::string& dir,
                           const std::function<void(int done, int total)>& progress = {});

}  // namespace marrt::synth
