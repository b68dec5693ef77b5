#include "tools/synth/sequence_writer.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <system_error>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "absl/strings/str_cat.h"
#include "server/core/camera/calibration_io.h"
#include "server/core/util/status_macros.h"

namespace marrt::synth {
namespace {

absl::Status MakeDir(const std::filesystem::path& path) {
  std::error_code ec;
  std::filesystem::create_directories(path, ec);
  if (ec) return absl::UnavailableError(absl::StrCat("cannot create directory '", path.string(), "': ", ec.message()));
  return absl::OkStatus();
}

absl::Status WritePng(const std::filesystem::path& path, const cv::Mat& image) {
  try {
    if (cv::imwrite(path.string(), image)) return absl::OkStatus();
  } catch (const cv::Exception& e) {
    return absl::UnavailableError(absl::StrCat("writing '", path.string(), "': ", e.what()));
  }
  return absl::UnavailableError(absl::StrCat("cannot write '", path.string(), "'"));
}

}  // namespace

cv::Mat DepthToMillimetres(const cv::Mat& depth_m) {
  cv::Mat mm(depth_m.size(), CV_16U);
  for (int r = 0; r < depth_m.rows; ++r) {
    const float* in = depth_m.ptr<float>(r);
    uint16_t* out = mm.ptr<uint16_t>(r);
    for (int c = 0; c < depth_m.cols; ++c) {
      const double v = std::isfinite(in[c]) && in[c] > 0.0f ? std::round(in[c] * 1000.0) : 0.0;
      out[c] = static_cast<uint16_t>(std::min(v, 65535.0));
    }
  }
  return mm;
}

std::string FrameFileName(int index) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%06d.png", index);
  return buf;
}

absl::Status WriteSequence(SyntheticSequence& sequence, const std::string& dir,
                           const std::function<void(int done, int total)>& progress) {
  const std::filesystem::path root(dir);
  MARRT_RETURN_IF_ERROR(MakeDir(root / "images"));
  MARRT_RETURN_IF_ERROR(MakeDir(root / "depth"));
  MARRT_RETURN_IF_ERROR(WriteCalibrationYaml((root / "calibration.yaml").string(), sequence.intrinsics()));
  MARRT_RETURN_IF_ERROR(WriteTumTrajectory((root / "groundtruth.tum").string(), sequence.GroundTruth()));
  const int n = sequence.num_frames();
  for (int i = 0; i < n; ++i) {
    MARRT_ASSIGN_OR_RETURN(SynthFrame frame, sequence.Render(i));
    MARRT_RETURN_IF_ERROR(WritePng(root / "images" / FrameFileName(i), frame.image));
    MARRT_RETURN_IF_ERROR(WritePng(root / "depth" / FrameFileName(i), DepthToMillimetres(frame.depth_m)));
    if (progress) progress(i + 1, n);
  }
  return absl::OkStatus();
}

}  // namespace marrt::synth
