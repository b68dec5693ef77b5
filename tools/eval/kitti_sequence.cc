#include "tools/eval/kitti_sequence.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "absl/strings/str_cat.h"
#include "server/core/util/status_macros.h"
#include "server/core/util/trajectory_io.h"

namespace marrt::eval {

absl::StatusOr<CameraIntrinsics> ReadKittiIntrinsics(const std::string& calib_path) {
  std::ifstream in(calib_path);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot open KITTI calibration '", calib_path, "'"));
  std::string line;
  if (!std::getline(in, line)) return absl::InvalidArgumentError(absl::StrCat(calib_path, ": empty"));
  std::istringstream ss(line);
  std::string first;
  ss >> first;
  if (first.empty() || first.back() != ':') ss.seekg(0);  // no "P0:" label: the numbers start the line
  double p[12];
  for (double& v : p) {
    if (!(ss >> v) || !std::isfinite(v)) {
      return absl::InvalidArgumentError(absl::StrCat(calib_path, ":1: expected P0 as 12 numbers (row-major 3x4)"));
    }
  }
  // P0 = K [I | 0]: no skew, last row (0 0 1 0), no translation (the left camera is the reference).
  const bool k_form = std::abs(p[1]) < 1e-9 && std::abs(p[4]) < 1e-9 && std::abs(p[8]) < 1e-9 &&
                      std::abs(p[9]) < 1e-9 && std::abs(p[10] - 1.0) < 1e-9 && std::abs(p[3]) < 1e-9 &&
                      std::abs(p[7]) < 1e-9 && std::abs(p[11]) < 1e-9;
  if (!k_form) return absl::InvalidArgumentError(absl::StrCat(calib_path, ":1: P0 is not of the form K [I | 0]"));
  CameraIntrinsics k;
  k.fx = p[0];
  k.cx = p[2];
  k.fy = p[5];
  k.cy = p[6];
  return k;
}

absl::StatusOr<ImageSequence> LoadKittiSequence(const std::string& dir, double fps) {
  ImageSequence seq;
  seq.name = absl::StrCat("KITTI ", dir);
  seq.fps = fps;
  MARRT_ASSIGN_OR_RETURN(seq.image_paths, ListFilesWithSuffix(dir + "/image_l", ".png"));
  MARRT_ASSIGN_OR_RETURN(seq.intrinsics, ReadKittiIntrinsics(dir + "/calib.txt"));
  const cv::Mat first = cv::imread(seq.image_paths.front(), cv::IMREAD_GRAYSCALE);
  if (first.empty()) return absl::NotFoundError(absl::StrCat("cannot read '", seq.image_paths.front(), "'"));
  seq.intrinsics.width = first.cols;
  seq.intrinsics.height = first.rows;
  MARRT_RETURN_IF_ERROR(seq.intrinsics.Check());
  MARRT_ASSIGN_OR_RETURN(seq.ground_truth, ReadKittiTrajectory(dir + "/poses.txt", fps));
  if (seq.ground_truth.size() != seq.image_paths.size()) {
    return absl::InvalidArgumentError(
        absl::StrCat(dir, ": ", seq.ground_truth.size(), " poses but ", seq.image_paths.size(), " images in image_l/"));
  }
  return seq;
}

}  // namespace marrt::eval
