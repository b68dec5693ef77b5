#include "server/core/camera/calibration_io.h"

#include <cmath>
#include <cstdlib>
#include <exception>
#include <fstream>
#include <limits>
#include <optional>
#include <vector>

#include <yaml-cpp/yaml.h>
#include <opencv2/core/persistence.hpp>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"
#include "server/core/util/bounded_file.h"
#include "server/core/util/status_macros.h"

namespace marrt {

absl::StatusOr<CameraIntrinsics> ReadCalibrationYaml(const std::string& path, int fallback_width, int fallback_height) {
  MARRT_ASSIGN_OR_RETURN(const std::string text, ReadBoundedFile(path, kMaxCalibrationBytes, "calibration file"));
  return ParseCalibrationYaml(text, path, fallback_width, fallback_height);
}

namespace {

// A YAML scalar as OpenCV writes numbers ("1.", ".Nan", "-.Inf" included); nullopt if it is none.
std::optional<double> Number(const YAML::Node& node) {
  if (!node.IsScalar()) return std::nullopt;
  std::string text = absl::AsciiStrToLower(absl::StripAsciiWhitespace(node.Scalar()));
  if (text == ".nan") return std::numeric_limits<double>::quiet_NaN();
  if (text == ".inf" || text == "+.inf") return std::numeric_limits<double>::infinity();
  if (text == "-.inf") return -std::numeric_limits<double>::infinity();
  if (text.empty()) return std::nullopt;
  char* end = nullptr;
  const double value = std::strtod(text.c_str(), &end);
  if (end != text.c_str() + text.size()) return std::nullopt;
  return value;
}

// An !!opencv-matrix (rows, cols, data), at most 16 x 16; nullopt when the key is absent.
absl::StatusOr<std::optional<std::vector<double>>> ReadMatrix(const YAML::Node& root, const char* key,
                                                              const std::string& path, int* rows, int* cols) {
  const YAML::Node node = root[key];
  if (!node.IsDefined() || node.IsNull()) return std::optional<std::vector<double>>();
  if (!node.IsMap()) return absl::InvalidArgumentError(absl::StrCat(path, ": `", key, "` is not an !!opencv-matrix"));
  const std::optional<double> r = Number(node["rows"]), c = Number(node["cols"]);
  auto whole_in_range = [](const std::optional<double>& v) {
    return v && std::isfinite(*v) && *v >= 1 && *v <= 16 && *v == std::floor(*v);
  };
  if (!whole_in_range(r) || !whole_in_range(c)) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": `", key, "` must have rows and cols from 1 to 16"));
  }
  *rows = static_cast<int>(*r);
  *cols = static_cast<int>(*c);
  const YAML::Node data = node["data"];
  if (!data.IsSequence() || data.size() != static_cast<size_t>(*rows) * static_cast<size_t>(*cols)) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": `", key, "` needs ", *rows * *cols, " numbers in `data` for ", *rows, "x", *cols));
  }
  std::vector<double> values;
  for (size_t i = 0; i < data.size(); ++i) {
    const std::optional<double> v = Number(data[i]);
    if (!v) return absl::InvalidArgumentError(absl::StrCat(path, ": `", key, "` data[", i, "] is not a number"));
    values.push_back(*v);
  }
  return std::optional<std::vector<double>>(std::move(values));
}

absl::StatusOr<CameraIntrinsics> ParseCalibrationNodes(const std::string& text, const std::string& path,
                                                       int fallback_width, int fallback_height) {
  // OpenCV's files open with "%YAML:1.0", which is not a YAML 1.2 directive: that line goes.
  absl::string_view body(text);
  if (absl::StartsWith(body, "%YAML:")) {
    const size_t eol = body.find('\n');
    body = eol == absl::string_view::npos ? absl::string_view() : body.substr(eol + 1);
  }
  YAML::Node root;
  try {
    root = YAML::Load(std::string(body));
  } catch (const std::exception& e) {
    return absl::InvalidArgumentError(absl::StrCat("calibration file '", path, "' is not valid YAML: ", e.what()));
  }
  if (!root.IsMap())
    return absl::InvalidArgumentError(absl::StrCat("calibration file '", path, "' is not a YAML mapping"));
  int rows = 0, cols = 0;
  MARRT_ASSIGN_OR_RETURN(const std::optional<std::vector<double>> k,
                         ReadMatrix(root, "camera_matrix", path, &rows, &cols));
  if (!k) return absl::InvalidArgumentError(absl::StrCat(path, ": missing `camera_matrix`"));
  if (rows != 3 || cols != 3) return absl::InvalidArgumentError(absl::StrCat(path, ": `camera_matrix` must be 3x3"));
  CameraIntrinsics cam;
  cam.fx = (*k)[0];
  cam.fy = (*k)[4];
  cam.cx = (*k)[2];
  cam.cy = (*k)[5];
  MARRT_ASSIGN_OR_RETURN(const std::optional<std::vector<double>> d,
                         ReadMatrix(root, "distortion_coefficients", path, &rows, &cols));
  if (d) {
    if (rows != 1 && cols != 1) {
      return absl::InvalidArgumentError(absl::StrCat(path, ": `distortion_coefficients` must be a row or a column"));
    }
    cam.distortion = *d;
  }
  int size[2] = {0, 0};
  const char* size_keys[2] = {"image_width", "image_height"};
  for (int i = 0; i < 2; ++i) {
    const YAML::Node node = root[size_keys[i]];
    if (!node.IsDefined() || node.IsNull()) continue;
    const std::optional<double> v = Number(node);
    if (!v || !std::isfinite(*v) || *v != std::floor(*v) || *v < 0 || *v > (1 << 20)) {
      return absl::InvalidArgumentError(absl::StrCat(path, ": `", size_keys[i], "` is not a whole number of pixels"));
    }
    size[i] = static_cast<int>(*v);
  }
  if (const YAML::Node node = root["rolling_shutter_readout_s"]; node.IsDefined() && !node.IsNull()) {
    const std::optional<double> v = Number(node);
    if (!v) return absl::InvalidArgumentError(absl::StrCat(path, ": `rolling_shutter_readout_s` is not a number"));
    cam.readout_s = *v;  // its range is the camera's Check below
  }
  cam.width = size[0] > 0 ? size[0] : fallback_width;
  cam.height = size[1] > 0 ? size[1] : fallback_height;
  if (cam.width <= 0 || cam.height <= 0) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": no `image_width`/`image_height` and none given"));
  }
  absl::Status st = cam.Check();
  if (!st.ok()) return absl::InvalidArgumentError(absl::StrCat(path, ": ", st.message()));
  return cam;
}

}  // namespace

// Read with yaml-cpp, not cv::FileStorage: OpenCV 4.6's YAML parser can loop forever on a
// malformed file (found by fuzz_calibration), and a calibration file may come from anyone.
absl::StatusOr<CameraIntrinsics> ParseCalibrationYaml(const std::string& text, const std::string& path,
                                                      int fallback_width, int fallback_height) {
  if (text.size() > kMaxCalibrationBytes) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": larger than ", kMaxCalibrationBytes, " bytes"));
  }
  try {
    return ParseCalibrationNodes(text, path, fallback_width, fallback_height);
  } catch (const std::exception& e) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": ", e.what()));
  }
}

absl::StatusOr<std::string> CalibrationYamlText(const CameraIntrinsics& intrinsics, const CalibrationQuality& quality) {
  MARRT_RETURN_IF_ERROR(intrinsics.Check());
  try {
    cv::FileStorage fs(".yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
    fs << "image_width" << intrinsics.width;
    fs << "image_height" << intrinsics.height;
    fs << "camera_matrix" << cv::Mat(intrinsics.CvK());
    fs << "distortion_coefficients" << intrinsics.CvDistortion();
    if (intrinsics.readout_s > 0.0) fs << "rolling_shutter_readout_s" << intrinsics.readout_s;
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
