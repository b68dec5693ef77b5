// Trajectory files: TUM (`t tx ty tz qx qy qz qw`, world_from_cam) and KITTI odometry
// (12 numbers a line, row-major 3x4 world_from_cam, no timestamps). Both are read into the
// project's one convention, world_from_cam as a Rigid3d.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "server/core/util/rigid3.h"

namespace marrt {

struct StampedPose {
  double timestamp_s = 0.0;
  Rigid3d world_from_cam;
};

using Trajectory = std::vector<StampedPose>;

// TUM RGB-D format. Lines starting with '#' and blank lines are skipped.
absl::StatusOr<Trajectory> ReadTumTrajectory(const std::string& path);
absl::Status WriteTumTrajectory(const std::string& path, const Trajectory& trajectory);
std::string FormatTumLine(const StampedPose& pose);

// KITTI odometry poses; line i gets timestamp i / fps.
absl::StatusOr<Trajectory> ReadKittiTrajectory(const std::string& path, double fps);

}  // namespace marrt
