#include "capture/board.h"

#include <cmath>
#include <map>
#include <string>

#include "core/error.h"
#include "core/strings.h"

namespace facework {

cv::Ptr<cv::aruco::Dictionary> BoardDictionary(const BoardSpec& board) {
  static const std::map<std::string, cv::aruco::PREDEFINED_DICTIONARY_NAME> names = {
      {"DICT_4X4_50", cv::aruco::DICT_4X4_50},     {"DICT_4X4_100", cv::aruco::DICT_4X4_100},
      {"DICT_4X4_250", cv::aruco::DICT_4X4_250},   {"DICT_4X4_1000", cv::aruco::DICT_4X4_1000},
      {"DICT_5X5_50", cv::aruco::DICT_5X5_50},     {"DICT_5X5_100", cv::aruco::DICT_5X5_100},
      {"DICT_5X5_250", cv::aruco::DICT_5X5_250},   {"DICT_5X5_1000", cv::aruco::DICT_5X5_1000},
      {"DICT_6X6_50", cv::aruco::DICT_6X6_50},     {"DICT_6X6_100", cv::aruco::DICT_6X6_100},
      {"DICT_6X6_250", cv::aruco::DICT_6X6_250},   {"DICT_6X6_1000", cv::aruco::DICT_6X6_1000},
      {"DICT_7X7_50", cv::aruco::DICT_7X7_50},     {"DICT_7X7_100", cv::aruco::DICT_7X7_100},
      {"DICT_7X7_250", cv::aruco::DICT_7X7_250},   {"DICT_7X7_1000", cv::aruco::DICT_7X7_1000},
      {"DICT_ARUCO_ORIGINAL", cv::aruco::DICT_ARUCO_ORIGINAL}};
  const auto it = names.find(board.dictionary);
  if (it == names.end()) {
    std::vector<std::string> known;
    for (const auto& [name, id] : names) known.push_back(name);
    throw Error(StrCat("board: unknown ArUco dictionary ", Quote(board.dictionary), " (expected one of ",
                       Join(known, ", "), ")"));
  }
  return cv::aruco::getPredefinedDictionary(it->second);
}

cv::Ptr<cv::aruco::CharucoBoard> CreateCharucoBoard(const BoardSpec& board) {
  FACEWORK_CHECK(board.type == BoardSpec::Type::kCharuco);
  const cv::Ptr<cv::aruco::Dictionary> dictionary = BoardDictionary(board);
  const int markers = board.squares_x * board.squares_y / 2;
  if (markers > dictionary->bytesList.rows) {
    throw Error(StrCat("board: a ", board.squares_x, "x", board.squares_y, " ChArUco board needs ", markers,
                       " markers, but ", board.dictionary, " has only ", dictionary->bytesList.rows));
  }
  return cv::aruco::CharucoBoard::create(board.squares_x, board.squares_y,
                                         static_cast<float>(board.square_size_m),
                                         static_cast<float>(board.marker_size_m), dictionary);
}

std::vector<Eigen::Vector3d> BoardCorners(const BoardSpec& board) {
  std::vector<Eigen::Vector3d> corners;
  for (int y = 1; y < board.squares_y; ++y) {
    for (int x = 1; x < board.squares_x; ++x) {
      corners.emplace_back(x * board.square_size_m, y * board.square_size_m, 0.0);
    }
  }
  return corners;
}

cv::Mat DrawBoardPattern(const BoardSpec& board, double px_per_m) {
  const int width = static_cast<int>(std::lround(board.squares_x * board.square_size_m * px_per_m));
  const int height = static_cast<int>(std::lround(board.squares_y * board.square_size_m * px_per_m));
  cv::Mat image;
  if (board.type == BoardSpec::Type::kCharuco) {
    CreateCharucoBoard(board)->draw(cv::Size(width, height), image, 0, 1);
    return image;
  }
  // A chessboard whose first square (top-left) is black, as OpenCV's samples.
  image.create(height, width, CV_8U);
  for (int y = 0; y < height; ++y) {
    const int sy = static_cast<int>(y / (board.square_size_m * px_per_m));
    for (int x = 0; x < width; ++x) {
      const int sx = static_cast<int>(x / (board.square_size_m * px_per_m));
      image.at<uint8_t>(y, x) = (sx + sy) % 2 == 0 ? 0 : 255;
    }
  }
  return image;
}

}  // namespace facework
