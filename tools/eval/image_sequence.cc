#include "tools/eval/image_sequence.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <system_error>

#include <opencv2/imgcodecs.hpp>

#include "absl/strings/str_cat.h"

namespace marrt::eval {

absl::StatusOr<cv::Mat> ReadGrayFrame(const ImageSequence& sequence, int index) {
  if (index < 0 || index >= sequence.num_frames()) {
    return absl::OutOfRangeError(
        absl::StrCat(sequence.name, ": frame ", index, " outside [0, ", sequence.num_frames(), ")"));
  }
  const std::string& path = sequence.image_paths[index];
  cv::Mat gray = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (gray.empty()) return absl::NotFoundError(absl::StrCat("cannot read image '", path, "'"));
  if (gray.cols != sequence.intrinsics.width || gray.rows != sequence.intrinsics.height) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": ", gray.cols, "x", gray.rows, " but the camera is ",
                                                   sequence.intrinsics.width, "x", sequence.intrinsics.height));
  }
  return gray;
}

absl::StatusOr<std::vector<std::string>> ListFilesWithSuffix(const std::string& dir, const std::string& suffix) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return absl::NotFoundError(absl::StrCat("no folder '", dir, "'"));
  std::vector<std::string> paths;
  for (const fs::directory_entry& entry : fs::directory_iterator(dir, ec)) {
    if (!entry.is_regular_file()) continue;
    const std::string name = entry.path().filename().string();
    if (name.size() > suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0) {
      paths.push_back(entry.path().string());
    }
  }
  if (ec) return absl::UnavailableError(absl::StrCat("cannot list '", dir, "': ", ec.message()));
  if (paths.empty()) return absl::NotFoundError(absl::StrCat("no *", suffix, " files in '", dir, "'"));
  std::sort(paths.begin(), paths.end());
  return paths;
}

int TrailingNumber(const std::string& path) {
  const std::string stem = std::filesystem::path(path).stem().string();
  size_t end = stem.size();
  while (end > 0 && !std::isdigit(static_cast<unsigned char>(stem[end - 1]))) --end;
  size_t begin = end;
  while (begin > 0 && std::isdigit(static_cast<unsigned char>(stem[begin - 1]))) --begin;
  if (begin == end || end - begin > 9) return -1;
  return std::stoi(stem.substr(begin, end - begin));
}

}  // namespace marrt::eval
