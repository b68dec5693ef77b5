// Board detection for the Camera Setup (thesis 4.1): the corners of a planar calibration board —
// a chessboard (inner corners, sub-pixel refined) or a ChArUco board (ArUco markers, then the
// interpolated chessboard corners) — with their positions on the board in metres. Used by the
// calibrator (CaCal, board_calibrator.h) and by the metric scale calibration (SCal, a board of
// known square size seen in a tracked frame). Complexity O(w·h) per image.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "absl/status/status.h"

namespace marrt {

enum class BoardType { kChessboard, kCharuco };

struct BoardSpec {
  BoardType board = BoardType::kChessboard;
  // Chessboard: inner corners along each side. ChArUco: squares along each side.
  int columns = 9;
  int rows = 6;
  // Square side and (ChArUco) marker side, metres.
  double square_size_m = 0.025;
  double marker_size_m = 0.0;
  // OpenCV ArUco dictionary name for ChArUco boards (DICT_4X4_50, DICT_5X5_100, DICT_6X6_250, ...).
  std::string charuco_dictionary = "DICT_4X4_50";

  // InvalidField naming `board.columns/rows`, `board.square_size_m`, `board.marker_size_m` or
  // `board.charuco_dictionary`.
  absl::Status Check() const;
};

struct BoardDetection {
  std::vector<cv::Point2f> corners;       // pixels
  std::vector<cv::Point3f> board_points;  // metres, on the board's z = 0 plane
  std::vector<int> ids;                   // corner ids (row-major for a chessboard)
};

// Detects the board in an 8-bit grey image (`spec` must pass Check()); false with the reason
// ("no 9x6 chessboard found") when it is not there.
bool DetectBoard(const cv::Mat& gray, const BoardSpec& spec, BoardDetection* detection, std::string* reason);

}  // namespace marrt
