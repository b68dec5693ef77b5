#include "server/core/camera/calibration_io.h"

#include <fstream>

#include <opencv2/core/persistence.hpp>

#include "absl/strings/str_cat.h"
#include "server/core/util/status_macros.h"

namespace marrt {

absl::StatusOr<CameraIntrinsics> ReadCalibrationYaml(const std::string& path, int fallback_width,
                                                     int fallback_height) {
  cv::FileStorage fs;
  try {
    if (!fs.open(path, cv::FileStorage::READ)) {
      return absl::NotFoundError(absl::StrCat("cannot open calibration file '", path, "'"));
    }
  } catch (const cv::Exception& e) {
    return absl::InvalidArgumentError(absl::StrCat("calibration file '", path, "' is not valid OpenCV YAML/XML: ", e.what()));
  }
  CameraIntrinsics cam;
  try {
    // A key that holds a scalar or a list would otherwise fail inside OpenCV with a message
    // that does not name it.
    for (const char* key : {"camera_matrix", "distortion_coefficients"}) {
      const cv::FileNode node = fs[key];
      if (!node.isNone() && !node.isMap()) {
        return absl::InvalidArgumentError(absl::StrCat(path, ": `", key, "` is not an !!opencv-matrix"));
      }
    }
    cv::Mat k, d;
    fs["camera_matrix"] >> k;
    if (k.empty()) return absl::InvalidArgumentError(absl::StrCat(path, ": missing `camera_matrix`"));
    if (k.rows != 3 || k.cols != 3) return absl::InvalidArgumentError(absl::StrCat(path, ": `camera_matrix` must be 3x3"));
    k.convertTo(k, CV_64F);
    cam.fx = k.at<double>(0, 0);
    cam.fy = k.at<double>(1, 1);
    cam.cx = k.at<double>(0, 2);
    cam.cy = k.at<double>(1, 2);
    fs["distortion_coefficients"] >> d;
    if (!d.empty()) {
      d.convertTo(d, CV_64F);
      d = d.reshape(1, 1);
      cam.distortion.assign(d.begin<double>(), d.end<double>());
    }
    int w = 0, h = 0;
    if (!fs["image_width"].empty()) fs["image_width"] >> w;
    if (!fs["image_height"].empty()) fs["image_height"] >> h;
    cam.width = w > 0 ? w : fallback_width;
    cam.height = h > 0 ? h : fallback_height;
  } catch (const cv::Exception& e) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": ", e.what()));
  }
  if (cam.width <= 0 || cam.height <= 0) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": no `image_width`/`image_height` and none given"));
  }
  absl::Status st = cam.Check();
  if (!st.ok()) return absl::InvalidArgumentError(absl::StrCat(path, ": ", st.message()));
  return cam;
}

absl::StatusOr<std::string> CalibrationYamlText(const CameraIntrinsics& intrinsics, const CalibrationQuality& quality) {
  MARRT_RETURN_IF_ERROR(intrinsics.Check());
  try {
    cv::FileStorage fs(".yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
    fs << "image_width" << intrinsics.width;
    fs << "image_height" << intrinsics.height;
    fs << "camera_matrix" << cv::Mat(intrinsics.CvK());
    fs << "distortion_coefficients" << intrinsics.CvDistortion();
    if (quality.rms_px >= 0.0) fs << "rms" << quality.rms_px;
    if (!quality.per_view_error_px.empty()) {
      fs << "per_view_reprojection_errors" << cv::Mat(quality.per_view_error_px, true);
    }
    return fs.releaseAndGetString();
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat("formatting calibration YAML: ", e.what()));
  }
}

absl::Status WriteCalibrationYaml(const std::string& path, const CameraIntrinsics& intrinsics,
                                  const CalibrationQuality& quality) {
  MARRT_ASSIGN_OR_RETURN(const std::string text, CalibrationYamlText(intrinsics, quality));
  std::ofstream out(path);
  if (!out) return absl::UnavailableError(absl::StrCat("cannot write '", path, "'"));
  out << text;
  return out ? absl::OkStatus() : absl::DataLossError(absl::StrCat("write to '", path, "' failed"));
}

absl::Status WriteCalibrationYaml(const std::string& path, const CameraIntrinsics& intrinsics, double rms) {
  CalibrationQuality quality;
  quality.rms_px = rms;
  return WriteCalibrationYaml(path, intrinsics, quality);
}

}  // namespace marrt
