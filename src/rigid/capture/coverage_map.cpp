#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "graspose/core/error.h"
#include "graspose/core/math.h"
#include "graspose/rigid/capture/capture.h"

namespace graspose::rigid {

int64_t CaptureCoverage::Count(int elevation_bin, int azimuth_bin) const {
  GRASPOSE_CHECK_ARG(elevation_bin >= 0 && elevation_bin < elevation_bins && azimuth_bin >= 0 &&
                         azimuth_bin < azimuth_bins,
                     "coverage cell (elevation " << elevation_bin << ", azimuth " << azimuth_bin
                                                 << ") is outside the " << elevation_bins << " x "
                                                 << azimuth_bins << " grid");
  return counts.at(static_cast<size_t>(elevation_bin * azimuth_bins + azimuth_bin));
}

int CaptureCoverage::CellsFilled() const {
  return static_cast<int>(
      std::count_if(counts.begin(), counts.end(), [](int64_t count) { return count > 0; }));
}

int64_t CaptureCoverage::Total() const {
  int64_t total = 0;
  for (int64_t count : counts) total += count;
  return total;
}

ViewAngles ViewAnglesOf(const geometry::RigidTransform& X_CO) {
  const Eigen::Vector3d p_OC = X_CO.inverse().translation();
  ViewAngles view;
  view.azimuth_rad = std::atan2(p_OC.y(), p_OC.x());
  if (view.azimuth_rad < 0) view.azimuth_rad += 2 * core::kPi;
  if (view.azimuth_rad >= 2 * core::kPi) view.azimuth_rad = 0;  // -0 rounding up to 2 pi.
  view.elevation_rad = std::atan2(p_OC.z(), p_OC.head<2>().norm());
  view.distance_m = p_OC.norm();
  return view;
}

std::pair<int, int> CoverageCell(const ViewAngles& view, int elevation_bins, int azimuth_bins) {
  GRASPOSE_CHECK_ARG(
      elevation_bins >= 1 && azimuth_bins >= 1,
      "CoverageCell: bin counts (" << elevation_bins << ", " << azimuth_bins << ") must be >= 1");
  const int azimuth =
      std::clamp(static_cast<int>(std::floor(view.azimuth_rad / (2 * core::kPi) * azimuth_bins)), 0,
                 azimuth_bins - 1);
  const int elevation = std::clamp(
      static_cast<int>(std::floor(view.elevation_rad / (core::kPi / 2) * elevation_bins)), 0,
      elevation_bins - 1);
  return {elevation, azimuth};
}

cv::Mat DrawCoverageImage(const CaptureCoverage& coverage) {
  GRASPOSE_CHECK_ARG(coverage.azimuth_bins >= 1 && coverage.elevation_bins >= 1 &&
                         coverage.counts.size() == static_cast<size_t>(coverage.azimuth_bins) *
                                                       static_cast<size_t>(coverage.elevation_bins),
                     "DrawCoverageImage: " << coverage.counts.size() << " counts for "
                                           << coverage.elevation_bins << " x "
                                           << coverage.azimuth_bins << " bins");
  const int cell = std::clamp(720 / coverage.azimuth_bins, 8, 56);
  const int grid_w = cell * coverage.azimuth_bins;
  const int grid_h = cell * coverage.elevation_bins;
  constexpr int kLeft = 64, kTop = 56, kBottom = 56, kLegendGap = 24, kLegendW = 18, kRight = 90;
  const int width = kLeft + grid_w + kLegendGap + kLegendW + kRight;
  const int height = kTop + std::max(grid_h, 120) + kBottom;
  cv::Mat image(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  const cv::Scalar black(0, 0, 0), grey(160, 160, 160);
  const int font = cv::FONT_HERSHEY_SIMPLEX;

  // Colour ramp (OpenCV's viridis, reversed so that few views are light, many dark).
  cv::Mat ramp(256, 1, CV_8UC1);
  for (int i = 0; i < 256; ++i) ramp.at<uchar>(i) = static_cast<uchar>(255 - i);
  cv::Mat lut;
  cv::applyColorMap(ramp, lut, cv::COLORMAP_VIRIDIS);
  const int64_t max_count =
      std::max<int64_t>(1, *std::max_element(coverage.counts.begin(), coverage.counts.end()));
  const auto colour_of = [&](int64_t count) {
    // Log scale: a cell with 1 view must stand out from an empty one, and 500 from 50.
    const double t =
        std::log1p(static_cast<double>(count)) / std::log1p(static_cast<double>(max_count));
    const int level = std::clamp(static_cast<int>(std::lround(40 + t * 215)), 0, 255);
    const cv::Vec3b c = lut.at<cv::Vec3b>(level);
    return std::make_pair(cv::Scalar(c[0], c[1], c[2]), level > 150);
  };

  for (int e = 0; e < coverage.elevation_bins; ++e) {
    for (int a = 0; a < coverage.azimuth_bins; ++a) {
      const int64_t count = coverage.Count(e, a);
      // Elevation grows upwards: bin 0 is the bottom row.
      const cv::Rect rect(kLeft + a * cell, kTop + (coverage.elevation_bins - 1 - e) * cell, cell,
                          cell);
      if (count > 0) {
        const auto [colour, dark] = colour_of(count);
        cv::rectangle(image, rect, colour, cv::FILLED);
        if (cell >= 24) {
          const std::string text = std::to_string(count);
          const double scale = text.size() > 3 ? 0.3 : 0.4;
          int baseline = 0;
          const cv::Size size = cv::getTextSize(text, font, scale, 1, &baseline);
          cv::putText(
              image, text,
              cv::Point(rect.x + (cell - size.width) / 2, rect.y + (cell + size.height) / 2), font,
              scale, dark ? cv::Scalar(255, 255, 255) : black, 1, cv::LINE_AA);
        }
      }
      cv::rectangle(image, rect, grey, 1);
    }
  }
  cv::rectangle(image, cv::Rect(kLeft, kTop, grid_w + 1, grid_h + 1), black, 1);

  // Axes: azimuth ticks at bin edges (at most about 12 labels), elevation ticks likewise.
  const int azimuth_step = std::max(1, coverage.azimuth_bins / 12);
  for (int a = 0; a <= coverage.azimuth_bins; a += azimuth_step) {
    const int x = kLeft + a * cell;
    cv::line(image, {x, kTop + grid_h}, {x, kTop + grid_h + 4}, black, 1);
    const std::string label =
        std::to_string(static_cast<int>(std::lround(360.0 * a / coverage.azimuth_bins)));
    cv::putText(image, label, {x - 4 * static_cast<int>(label.size()), kTop + grid_h + 18}, font,
                0.4, black, 1, cv::LINE_AA);
  }
  cv::putText(image, "azimuth around the object's z axis (deg)",
              {kLeft + grid_w / 2 - 150, kTop + grid_h + 42}, font, 0.45, black, 1, cv::LINE_AA);
  const int elevation_step = std::max(1, coverage.elevation_bins / 9);
  for (int e = 0; e <= coverage.elevation_bins; e += elevation_step) {
    const int y = kTop + grid_h - e * cell;
    cv::line(image, {kLeft - 4, y}, {kLeft, y}, black, 1);
    const std::string label =
        std::to_string(static_cast<int>(std::lround(90.0 * e / coverage.elevation_bins)));
    cv::putText(image, label, {kLeft - 12 - 8 * static_cast<int>(label.size()), y + 4}, font, 0.4,
                black, 1, cv::LINE_AA);
  }
  cv::putText(image, "elevation above the board (deg)", {4, kTop - 8}, font, 0.45, black, 1,
              cv::LINE_AA);
  std::ostringstream title;
  title << "views per cell: " << coverage.CellsFilled() << " of " << coverage.counts.size()
        << " cells filled, " << coverage.Total() << " labelled views";
  cv::putText(image, title.str(), {4, 22}, font, 0.5, black, 1, cv::LINE_AA);

  // Legend: a vertical bar from 1 view (bottom) to the largest count (top), plus "0" in white.
  const int legend_x = kLeft + grid_w + kLegendGap;
  const int legend_h = std::max(grid_h, 120) - 30;
  for (int y = 0; y < legend_h; ++y) {
    const double t = 1.0 - static_cast<double>(y) / std::max(1, legend_h - 1);
    const int64_t count = std::max<int64_t>(
        1, std::llround(std::expm1(t * std::log1p(static_cast<double>(max_count)))));
    cv::line(image, {legend_x, kTop + y}, {legend_x + kLegendW, kTop + y}, colour_of(count).first,
             1);
  }
  cv::rectangle(image, cv::Rect(legend_x, kTop, kLegendW + 1, legend_h), black, 1);
  cv::putText(image, std::to_string(max_count), {legend_x + kLegendW + 4, kTop + 10}, font, 0.4,
              black, 1, cv::LINE_AA);
  cv::putText(image, "1", {legend_x + kLegendW + 4, kTop + legend_h}, font, 0.4, black, 1,
              cv::LINE_AA);
  const cv::Rect empty(legend_x, kTop + legend_h + 10, kLegendW + 1, 14);
  cv::rectangle(image, empty, black, 1);
  cv::putText(image, "0", {legend_x + kLegendW + 4, kTop + legend_h + 22}, font, 0.4, black, 1,
              cv::LINE_AA);
  cv::putText(image, "views", {legend_x - 6, kTop - 8}, font, 0.4, black, 1, cv::LINE_AA);
  return image;
}

}  // namespace graspose::rigid
