// Loader of a ViSP simulated sequence (Inria ViSP's model-based-tracker test data) in the layout
// of ../shared/data/visp/Castle-simu: `Images/Image_NNNN.png`, `CameraPose/Camera_NNN.txt` (a
// 4x4 homogeneous matrix cMo, i.e. T_cam_from_world with the object frame as the world) and
// `Config/*.xml` (`<camera><px/><py/><u0/><v0/></camera>`: ViSP's fx, fy, cx, cy, no distortion).
// The conversion to the project's convention is world_from_cam = cMo⁻¹. Images and poses are
// paired by the number in their names (Image_0001 <-> Camera_001). Timestamps: index / fps (the
// set has none; 30 Hz nominal).
#pragma once

#include <string>

#include "absl/status/statusor.h"
#include "server/core/camera/camera_intrinsics.h"
#include "server/core/util/rigid3.h"
#include "tools/eval/image_sequence.h"

namespace marrt::eval {

// fx, fy, cx, cy from the first <camera> element of a ViSP XML configuration (width and
// height are left 0); InvalidArgument naming the missing element.
absl::StatusOr<CameraIntrinsics> ReadVispCameraXml(const std::string& xml_path);

// A ViSP pose file: 16 numbers, a row-major 4x4 homogeneous cMo, returned as cam_from_world.
// InvalidArgument when it is not 16 finite numbers, its last row is not (0 0 0 1) or its 3x3 is
// not a rotation.
absl::StatusOr<Rigid3d> ReadVispCamFromWorld(const std::string& pose_path);

// NotFound when a folder, the configuration or an image's pose is missing.
absl::StatusOr<ImageSequence> LoadVispSequence(const std::string& dir, double fps = 30.0);

}  // namespace marrt::eval
