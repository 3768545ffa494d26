#include "graspose/io/filmstrip.h"

#include <algorithm>
#include <opencv2/imgproc.hpp>

#include "graspose/core/error.h"

namespace graspose::io {

cv::Mat TileFilmstrip(const std::vector<cv::Mat>& frames, int columns, int tile_width_px,
                      const std::string& title, const cv::Scalar& title_bgr) {
  GRASPOSE_CHECK_ARG(!frames.empty(), "TileFilmstrip: there are no frames");
  GRASPOSE_CHECK_ARG(columns >= 1 && tile_width_px >= 32,
                     "TileFilmstrip: columns (" << columns << ") must be >= 1 and tile_width_px ("
                                                << tile_width_px << ") >= 32");
  for (const cv::Mat& frame : frames) {
    GRASPOSE_CHECK_ARG(!frame.empty() && frame.type() == CV_8UC3,
                       "TileFilmstrip: every frame must be a colour image (CV_8UC3)");
  }
  const cv::Size source = frames.front().size();
  const int tile_h = std::max(1, tile_width_px * source.height / source.width);
  const int count = static_cast<int>(frames.size());
  const int cols = std::min(columns, count);
  const int rows = (count + cols - 1) / cols;
  const int title_h = 28;
  cv::Mat strip(title_h + rows * tile_h, cols * tile_width_px, CV_8UC3, cv::Scalar(40, 40, 40));
  for (int k = 0; k < count; ++k) {
    cv::Mat tile;
    cv::resize(frames[static_cast<size_t>(k)], tile, cv::Size(tile_width_px, tile_h), 0, 0,
               cv::INTER_AREA);
    tile.copyTo(strip(cv::Rect((k % cols) * tile_width_px, title_h + (k / cols) * tile_h,
                               tile_width_px, tile_h)));
  }
  cv::putText(strip, title, cv::Point(6, 19), cv::FONT_HERSHEY_SIMPLEX, 0.55, title_bgr, 1,
              cv::LINE_AA);
  return strip;
}

cv::Mat SideBySide(const cv::Mat& left, const cv::Mat& right) {
  GRASPOSE_CHECK_ARG(left.type() == CV_8UC3 && right.type() == CV_8UC3,
                     "SideBySide: both images must be CV_8UC3");
  cv::Mat scaled;
  const int width = std::max(1, right.cols * left.rows / right.rows);
  cv::resize(right, scaled, cv::Size(width, left.rows), 0, 0, cv::INTER_AREA);
  cv::Mat both;
  cv::hconcat(left, scaled, both);
  return both;
}

}  // namespace graspose::io
