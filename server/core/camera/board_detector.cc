#include "server/core/camera/board_detector.h"

#include <cmath>
#include <map>

#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "server/core/util/field_error.h"

namespace marrt {
namespace {

const std::map<std::string, int>& DictionaryNames() {
  static const auto* names = new std::map<std::string, int>{
      {"DICT_4X4_50", cv::aruco::DICT_4X4_50},
      {"DICT_4X4_100", cv::aruco::DICT_4X4_100},
      {"DICT_4X4_250", cv::aruco::DICT_4X4_250},
      {"DICT_5X5_50", cv::aruco::DICT_5X5_50},
      {"DICT_5X5_100", cv::aruco::DICT_5X5_100},
      {"DICT_5X5_250", cv::aruco::DICT_5X5_250},
      {"DICT_6X6_50", cv::aruco::DICT_6X6_50},
      {"DICT_6X6_100", cv::aruco::DICT_6X6_100},
      {"DICT_6X6_250", cv::aruco::DICT_6X6_250},
      {"DICT_7X7_50", cv::aruco::DICT_7X7_50},
      {"DICT_ARUCO_ORIGINAL", cv::aruco::DICT_ARUCO_ORIGINAL},
  };
  return *names;
}
}  // namespace

absl::Status BoardSpec::Check() const {
  const int min_side = board == BoardType::kChessboard ? 2 : 3;
  if (columns < min_side || rows < min_side) {
    return InvalidField("board.columns/rows",
                        absl::StrCat("must both be at least ", min_side, ", got ", columns, "x", rows));
  }
  if (!(square_size_m > 0.0) || !std::isfinite(square_size_m)) {
    return InvalidField("board.square_size_m", "must be a positive number of metres");
  }
  if (board == BoardType::kCharuco) {
    if (!(marker_size_m > 0.0 && marker_size_m < square_size_m)) {
      return InvalidField("board.marker_size_m", "must be positive and smaller than the square");
    }
    if (!DictionaryNames().count(charuco_dictionary)) {
      return InvalidField("board.charuco_dictionary", absl::StrCat("unknown dictionary '", charuco_dictionary, "'"));
    }
  }
  return absl::OkStatus();
}

bool DetectBoard(const cv::Mat& gray, const BoardSpec& spec, BoardDetection* detection, std::string* reason) {
  std::vector<cv::Point2f>* corners = &detection->corners;
  std::vector<cv::Point3f>* board = &detection->board_points;
  std::vector<int>* ids = &detection->ids;
  corners->clear();
  board->clear();
  ids->clear();
  const float s = static_cast<float>(spec.square_size_m);
  if (spec.board == BoardType::kChessboard) {
    const cv::Size pattern(spec.columns, spec.rows);
    const int flags = cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK;
    if (!cv::findChessboardCorners(gray, pattern, *corners, flags)) {
      *reason = absl::StrCat("no ", spec.columns, "x", spec.rows, " chessboard found");
      return false;
    }
    cv::cornerSubPix(gray, *corners, cv::Size(11, 11), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS | cv::TermCriteria::COUNT, 30, 0.01));
    for (int i = 0; i < spec.rows * spec.columns; ++i) {
      const int row = i / spec.columns, column = i % spec.columns;
      board->emplace_back(s * static_cast<float>(column), s * static_cast<float>(row), 0.f);
      ids->push_back(i);
    }
    return true;
  }
  const cv::Ptr<cv::aruco::Dictionary> dictionary =
      cv::aruco::getPredefinedDictionary(DictionaryNames().at(spec.charuco_dictionary));
  const cv::Ptr<cv::aruco::CharucoBoard> charuco =
      cv::aruco::CharucoBoard::create(spec.columns, spec.rows, s, static_cast<float>(spec.marker_size_m), dictionary);
  std::vector<std::vector<cv::Point2f>> marker_corners;
  std::vector<int> marker_ids;
  cv::aruco::detectMarkers(gray, dictionary, marker_corners, marker_ids);
  if (marker_ids.empty()) {
    *reason = "no ChArUco markers found";
    return false;
  }
  cv::aruco::interpolateCornersCharuco(marker_corners, marker_ids, gray, charuco, *corners, *ids);
  // Fewer than 6 corners (or all on one line) cannot constrain a homography well.
  if (corners->size() < 6) {
    *reason = absl::StrCat("only ", corners->size(), " ChArUco corners found");
    return false;
  }
  for (int id : *ids) board->push_back(charuco->chessboardCorners[id]);
  return true;
}

}  // namespace marrt
