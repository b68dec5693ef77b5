// Loader of a KITTI odometry sequence (Geiger et al., CVPR 2012) in the layout of
// ../shared/data/kitti_seq1: `image_l/NNNNNN.png` (left grey camera), `calib.txt` (first line:
// P0, 12 numbers row-major, optionally prefixed "P0:"), `poses.txt` (12 numbers a line,
// row-major 3x4 T_world_from_cam of the left camera, the first the identity). KITTI's poses are
// already world_from_cam, so the conversion is the reading itself (trajectory_io.h); the
// intrinsics come from P0 = K [I | 0] (fx, fy, cx, cy), the image size from the first image.
// Timestamps: index / fps (KITTI records at 10 Hz).
#pragma once

#include <string>

#include "absl/status/statusor.h"
#include "server/core/camera/camera_intrinsics.h"
#include "tools/eval/image_sequence.h"

namespace marrt::eval {

// K from the first projection matrix of a KITTI calib.txt; width and height are left 0.
// InvalidArgument naming the line when it is not 12 numbers or not of the form K [I | 0].
absl::StatusOr<CameraIntrinsics> ReadKittiIntrinsics(const std::string& calib_path);

// NotFound when a file is missing; InvalidArgument when the poses and images disagree in count.
absl::StatusOr<ImageSequence> LoadKittiSequence(const std::string& dir, double fps = 10.0);

}  // namespace marrt::eval
