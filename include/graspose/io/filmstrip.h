// Filmstrips: frames of an episode tiled row by row under a title line, for the reports and
// the benchmarks' pictures (cloth unfolding, next-best-view episodes).
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace graspose::io {

/// Tiles `frames` (CV_8UC3, any sizes; each resized to tile_width_px wide, the first frame's
/// aspect) in rows of `columns`, under a 28 px title bar with `title` in `title_bgr`. Throws
/// std::invalid_argument if there are no frames, a frame is not CV_8UC3, columns < 1 or
/// tile_width_px < 32.
cv::Mat TileFilmstrip(const std::vector<cv::Mat>& frames, int columns, int tile_width_px,
                      const std::string& title,
                      const cv::Scalar& title_bgr = cv::Scalar(230, 230, 230));

/// Two images side by side (the second scaled to the first's height), CV_8UC3.
cv::Mat SideBySide(const cv::Mat& left, const cv::Mat& right);

}  // namespace graspose::io
