#include "tools/eval/visp_sequence.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"
#include "server/core/util/status_macros.h"

namespace marrt::eval {
namespace {

// The text between <tag> and </tag> in `xml` from `from` on; npos-safe.
bool ElementText(const std::string& xml, const std::string& tag, size_t from, std::string* text) {
  const std::string open = absl::StrCat("<", tag, ">"), close = absl::StrCat("</", tag, ">");
  const size_t b = xml.find(open, from);
  if (b == std::string::npos) return false;
  const size_t e = xml.find(close, b + open.size());
  if (e == std::string::npos) return false;
  *text = xml.substr(b + open.size(), e - b - open.size());
  return true;
}

}  // namespace

absl::StatusOr<CameraIntrinsics> ReadVispCameraXml(const std::string& xml_path) {
  std::ifstream in(xml_path);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot open ViSP configuration '", xml_path, "'"));
  const std::string xml((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::string camera;
  if (!ElementText(xml, "camera", 0, &camera)) {
    return absl::InvalidArgumentError(absl::StrCat(xml_path, ": no <camera> element"));
  }
  CameraIntrinsics k;
  const std::pair<const char*, double*> fields[] = {{"px", &k.fx}, {"py", &k.fy}, {"u0", &k.cx}, {"v0", &k.cy}};
  for (const auto& [tag, value] : fields) {
    std::string text;
    if (!ElementText(camera, tag, 0, &text) || !absl::SimpleAtod(absl::StripAsciiWhitespace(text), value) ||
        !std::isfinite(*value)) {
      return absl::InvalidArgumentError(absl::StrCat(xml_path, ": <camera><", tag, "> is missing or not a number"));
    }
  }
  return k;
}

absl::StatusOr<Rigid3d> ReadVispCamFromWorld(const std::string& pose_path) {
  std::ifstream in(pose_path);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot open ViSP pose '", pose_path, "'"));
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) {
      if (!(in >> m(r, c)) || !std::isfinite(m(r, c))) {
        return absl::InvalidArgumentError(absl::StrCat(pose_path, ": expected 16 numbers (row-major 4x4 cMo)"));
      }
    }
  }
  std::string rest;
  if (in >> rest) return absl::InvalidArgumentError(absl::StrCat(pose_path, ": more than 16 values"));
  if ((m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9) {
    return absl::InvalidArgumentError(absl::StrCat(pose_path, ": last row is not (0 0 0 1)"));
  }
  // The files print single-precision rotations: orthonormal to ~1e-6.
  const Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
  if ((r.transpose() * r - Eigen::Matrix3d::Identity()).norm() > 1e-4 || r.determinant() < 0.0) {
    return absl::InvalidArgumentError(
        absl::StrCat(pose_path, ": the upper 3x3 is not a rotation (orthonormal, det +1)"));
  }
  return Rigid3d(r, Eigen::Vector3d(m.topRightCorner<3, 1>()));
}

absl::StatusOr<ImageSequence> LoadVispSequence(const std::string& dir, double fps) {
  ImageSequence seq;
  seq.name = absl::StrCat("ViSP ", dir);
  seq.fps = fps;
  MARRT_ASSIGN_OR_RETURN(const std::vector<std::string> configs, ListFilesWithSuffix(dir + "/Config", ".xml"));
  // Every configuration of a set holds the same camera; the first by name is read.
  MARRT_ASSIGN_OR_RETURN(seq.intrinsics, ReadVispCameraXml(configs.front()));
  MARRT_ASSIGN_OR_RETURN(seq.image_paths, ListFilesWithSuffix(dir + "/Images", ".png"));
  for (const std::string& image : seq.image_paths) {
    const int n = TrailingNumber(image);
    if (n < 0) return absl::InvalidArgumentError(absl::StrCat(image, ": no frame number in the name"));
    char name[64];
    std::snprintf(name, sizeof(name), "/CameraPose/Camera_%03d.txt", n);
    MARRT_ASSIGN_OR_RETURN(const Rigid3d cam_from_world, ReadVispCamFromWorld(dir + name));
    seq.ground_truth.push_back({seq.Timestamp(static_cast<int>(seq.ground_truth.size())), cam_from_world.Inverse()});
  }
  const cv::Mat first = cv::imread(seq.image_paths.front(), cv::IMREAD_GRAYSCALE);
  if (first.empty()) return absl::NotFoundError(absl::StrCat("cannot read '", seq.image_paths.front(), "'"));
  seq.intrinsics.width = first.cols;
  seq.intrinsics.height = first.rows;
  MARRT_RETURN_IF_ERROR(seq.intrinsics.Check());
  return seq;
}

}  // namespace marrt::eval
