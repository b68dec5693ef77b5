#include "server/core/util/trajectory_io.h"

#include <cctype>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "absl/strings/str_cat.h"

namespace marrt {
namespace {

bool SkipLine(const std::string& line) {
  for (char c : line) {
    if (c == '#') return true;
    if (!std::isspace(static_cast<unsigned char>(c))) return false;
  }
  return true;
}

// True when nothing but whitespace is left: a line with extra columns is another format (a KITTI
// line read as TUM would otherwise become a wrong pose without a word).
bool AtEnd(std::istringstream& ss) {
  ss >> std::ws;
  return ss.eof();
}

}  // namespace

absl::StatusOr<Trajectory> ReadTumTrajectory(const std::string& path) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot open TUM trajectory '", path, "'"));
  Trajectory out;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (SkipLine(line)) continue;
    std::istringstream ss(line);
    double v[8];
    for (double& x : v) {
      if (!(ss >> x)) {
        return absl::InvalidArgumentError(
            absl::StrCat(path, ":", line_no, ": expected 8 numbers `t tx ty tz qx qy qz qw`"));
      }
    }
    if (!AtEnd(ss)) {
      return absl::InvalidArgumentError(
          absl::StrCat(path, ":", line_no, ": more than 8 values; expected `t tx ty tz qx qy qz qw`"));
    }
    const Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
    if (!std::isfinite(q.norm()) || q.norm() < 1e-9) {
      return absl::InvalidArgumentError(absl::StrCat(path, ":", line_no, ": quaternion is zero or not finite"));
    }
    out.push_back({v[0], Rigid3d(q, Eigen::Vector3d(v[1], v[2], v[3]))});
  }
  return out;
}

std::string FormatTumLine(const StampedPose& pose) {
  const auto& q = pose.world_from_cam.rotation;
  const auto& t = pose.world_from_cam.translation;
  char buf[256];
  std::snprintf(buf, sizeof(buf), "%.6f %.9f %.9f %.9f %.9f %.9f %.9f %.9f", pose.timestamp_s, t.x(), t.y(), t.z(),
                q.x(), q.y(), q.z(), q.w());
  return buf;
}

absl::Status WriteTumTrajectory(const std::string& path, const Trajectory& trajectory) {
  std::ofstream out(path);
  if (!out) return absl::UnavailableError(absl::StrCat("cannot write '", path, "'"));
  out << "# timestamp tx ty tz qx qy qz qw (world_from_cam)\n";
  for (const auto& p : trajectory) out << FormatTumLine(p) << '\n';
  return out ? absl::OkStatus() : absl::DataLossError(absl::StrCat("write to '", path, "' failed"));
}

absl::StatusOr<Trajectory> ReadKittiTrajectory(const std::string& path, double fps) {
  if (!(fps > 0.0)) return absl::InvalidArgumentError("fps must be positive");
  std::ifstream in(path);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot open KITTI trajectory '", path, "'"));
  Trajectory out;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (SkipLine(line)) continue;
    std::istringstream ss(line);
    Eigen::Matrix<double, 3, 4> m;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) {
        if (!(ss >> m(r, c))) {
          return absl::InvalidArgumentError(absl::StrCat(path, ":", line_no, ": expected 12 numbers (row-major 3x4)"));
        }
      }
    }
    if (!AtEnd(ss)) {
      return absl::InvalidArgumentError(
          absl::StrCat(path, ":", line_no, ": more than 12 values; expected a row-major 3x4"));
    }
    // KITTI prints 7 significant digits, so a true rotation is orthonormal to ~1e-6; anything far
    // off (a projection matrix, a garbled file) would otherwise be silently turned
    // into some other rotation by the quaternion conversion.
    const Eigen::Matrix3d r = m.leftCols<3>();
    if (!m.allFinite() || (r.transpose() * r - Eigen::Matrix3d::Identity()).norm() > 1e-3 || r.determinant() < 0.0) {
      return absl::InvalidArgumentError(
          absl::StrCat(path, ":", line_no, ": the left 3x3 is not a rotation (orthonormal, det +1)"));
    }
    out.push_back({static_cast<double>(out.size()) / fps, Rigid3d::FromMatrix3x4(m)});
  }
  return out;
}

}  // namespace marrt
