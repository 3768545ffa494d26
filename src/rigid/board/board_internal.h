// Private to the rigid module: the OpenCV aruco objects behind a BoardConfig. Public headers
// never include OpenCV aruco.
#pragma once

#include <opencv2/aruco.hpp>
#include <opencv2/aruco/charuco.hpp>

#include "graspose/rigid/board/board.h"

namespace graspose::rigid::internal {

/// The board's dictionary (predefined or read from dictionary_file). Throws as
/// LoadBoardDictionaryInfo(): std::invalid_argument for an invalid config or ids that the
/// dictionary lacks, std::runtime_error naming an unreadable dictionary file.
cv::Ptr<cv::aruco::Dictionary> LoadDictionary(const BoardConfig& config);

/// The cv::aruco::CharucoBoard of a ChArUco config, with ids first_marker_id, ... (needed by
/// cv::aruco::interpolateCornersCharuco; its layout equals BoardMarkerCorners()). Throws
/// std::invalid_argument for an invalid or grid config.
cv::Ptr<cv::aruco::CharucoBoard> MakeCharucoBoard(const BoardConfig& config,
                                                  const cv::Ptr<cv::aruco::Dictionary>& dictionary);

}  // namespace graspose::rigid::internal
