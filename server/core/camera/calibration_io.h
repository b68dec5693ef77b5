// Camera Setup (thesis 4.1.2, CaCal's output): OpenCV-compatible calibration YAML —
// `camera_matrix`, `distortion_coefficients`, `image_width`, `image_height` (and, when written by
// the calibrator, `rms` and per-view errors). The reader accepts files written by OpenCV's own
// calibration sample and checks what it reads.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "server/core/camera/camera_intrinsics.h"

namespace marrt {

// The largest calibration file read.
inline constexpr size_t kMaxCalibrationBytes = 1 << 20;

// Reads a calibration. If the file has no image size, `fallback_width/height` are used (0: error).
absl::StatusOr<CameraIntrinsics> ReadCalibrationYaml(const std::string& path, int fallback_width = 0,
                                                     int fallback_height = 0);
// The same from the file's text; errors name `path`.
absl::StatusOr<CameraIntrinsics> ParseCalibrationYaml(const std::string& text, const std::string& path,
                                                      int fallback_width = 0, int fallback_height = 0);
// How well a calibration fits its views, written beside it when known.
struct CalibrationQuality {
  double rms_px = -1.0;  // < 0: unknown
  std::vector<double> per_view_error_px;
};

absl::StatusOr<std::string> CalibrationYamlText(const CameraIntrinsics& intrinsics, const CalibrationQuality& quality);
absl::Status WriteCalibrationYaml(const std::string& path, const CameraIntrinsics& intrinsics,
                                  const CalibrationQuality& quality);
absl::Status WriteCalibrationYaml(const std::string& path, const CameraIntrinsics& intrinsics, double rms = -1.0);

}  // namespace marrt
