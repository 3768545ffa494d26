#include "graspose/cloth/edges/depth_edges.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "graspose/core/error.h"
#include "graspose/io/config_archive.h"

namespace graspose::cloth {

namespace {

std::string TypeName(const cv::Mat& image) {
  if (image.type() == CV_8UC1) return "8-bit grey";
  if (image.type() == CV_8UC3) return "8-bit colour";
  if (image.type() == CV_8UC4) return "8-bit colour with alpha";
  return "OpenCV type " + std::to_string(image.type());
}

}  // namespace

void DepthEdgeConfig::ValidateOrThrow() const {
  GRASPOSE_CHECK_ARG(
      band_half_width_m > 0.0 && band_half_width_m <= 2.0,
      "DepthEdgeConfig: band_half_width_m (" << band_half_width_m << ") must be in (0, 2]");
  GRASPOSE_CHECK_ARG(canny_low > 0.0 && canny_low <= canny_high && canny_high <= 1000.0,
                     "DepthEdgeConfig: Canny thresholds (" << canny_low << ", " << canny_high
                                                           << ") must have 0 < low <= high <= "
                                                              "1000");
  GRASPOSE_CHECK_ARG(min_component_px >= 0,
                     "DepthEdgeConfig: min_component_px (" << min_component_px << ") must be >= 0");
}

template <typename Archive>
void Serialize(Archive& a, DepthEdgeConfig& c) {
  a.Field("band_half_width_m", c.band_half_width_m);
  a.Field("canny_low", c.canny_low);
  a.Field("canny_high", c.canny_high);
  a.Field("min_component_px", c.min_component_px);
}
GRASPOSE_INSTANTIATE_SERIALIZE(DepthEdgeConfig);

cv::Mat DepthInMetres(const cv::Mat& depth) {
  GRASPOSE_CHECK_ARG(!depth.empty(), "the depth image is empty");
  if (depth.type() == CV_32FC1) return depth;
  GRASPOSE_CHECK_ARG(depth.type() == CV_16UC1,
                     "the depth image is " << TypeName(depth)
                                           << "; depth must be 16-bit (mm, as a Kinect writes it)");
  cv::Mat metres;
  depth.convertTo(metres, CV_32FC1, 1e-3);
  return metres;
}

DepthEdges ExtractDepthEdges(const cv::Mat& depth, double z_ee_m, const DepthEdgeConfig& config) {
  config.ValidateOrThrow();
  GRASPOSE_CHECK_ARG(std::isfinite(z_ee_m) && z_ee_m > 0.0,
                     "the gripper's depth (" << z_ee_m << " m) must be finite and > 0");
  const cv::Mat z = DepthInMetres(depth);
  int valid = 0;
  for (int r = 0; r < z.rows; ++r) {
    for (int c = 0; c < z.cols; ++c) {
      const float v = z.at<float>(r, c);
      GRASPOSE_CHECK_ARG(std::isfinite(v), "the depth image has a non-finite value at pixel ("
                                               << c << ", " << r << ")");
      if (v > 0.0f) ++valid;
    }
  }
  GRASPOSE_CHECK_ARG(valid > 0, "the depth image holds no reading (every pixel is 0)");
  const double low = z_ee_m - config.band_half_width_m;
  const double high = z_ee_m + config.band_half_width_m;
  DepthEdges out;
  out.band = cv::Mat::zeros(z.size(), CV_8UC1);
  cv::Mat normalised(z.size(), CV_8UC1, cv::Scalar(255));
  for (int r = 0; r < z.rows; ++r) {
    for (int c = 0; c < z.cols; ++c) {
      const float v = z.at<float>(r, c);
      if (v <= 0.0f || v < low || v > high) continue;
      out.band.at<uint8_t>(r, c) = 255;
    }
  }
  // Drop specks: connected parts of the band smaller than min_component_px.
  if (config.min_component_px > 0) {
    cv::Mat labels, stats, centroids;
    const int count = cv::connectedComponentsWithStats(out.band, labels, stats, centroids, 8);
    for (int r = 0; r < z.rows; ++r) {
      for (int c = 0; c < z.cols; ++c) {
        const int label = labels.at<int>(r, c);
        if (label > 0 && label < count &&
            stats.at<int>(label, cv::CC_STAT_AREA) < config.min_component_px) {
          out.band.at<uint8_t>(r, c) = 0;
        }
      }
    }
  }
  GRASPOSE_CHECK_ARG(cv::countNonZero(out.band) > 0,
                     "no cloth within " << config.band_half_width_m << " m of the gripper's depth ("
                                        << z_ee_m << " m): the depth band is empty");
  for (int r = 0; r < z.rows; ++r) {
    for (int c = 0; c < z.cols; ++c) {
      if (out.band.at<uint8_t>(r, c) == 0) continue;
      const double t = (z.at<float>(r, c) - low) / (high - low);
      normalised.at<uint8_t>(r, c) = static_cast<uint8_t>(std::lround(254.0 * t));
    }
  }
  cv::Canny(normalised, out.edges, config.canny_low, config.canny_high, 3, true);
  // Keep the edges on the cloth and on its silhouette (the pixel next to the background).
  cv::Mat near_band;
  cv::dilate(out.band, near_band, cv::Mat::ones(3, 3, CV_8UC1));
  out.edges &= near_band;
  cv::findNonZero(out.edges, out.pixels);
  GRASPOSE_CHECK_ARG(!out.pixels.empty(), "the depth band holds no edges (a flat or empty view)");
  std::sort(out.pixels.begin(), out.pixels.end(), [](const cv::Point& a, const cv::Point& b) {
    return a.y != b.y ? a.y < b.y : a.x < b.x;
  });
  return out;
}

std::optional<double> DepthAt(const cv::Mat& depth_m, cv::Point pixel, int radius_px,
                              const cv::Mat& band) {
  const cv::Rect image(0, 0, depth_m.cols, depth_m.rows);
  const auto reads = [&](cv::Point q) {
    return image.contains(q) && depth_m.at<float>(q) > 0.0f &&
           (band.empty() || band.at<uint8_t>(q) != 0);
  };
  if (reads(pixel)) return depth_m.at<float>(pixel);
  std::vector<float> near;
  for (int dy = -radius_px; dy <= radius_px; ++dy) {
    for (int dx = -radius_px; dx <= radius_px; ++dx) {
      const cv::Point q(pixel.x + dx, pixel.y + dy);
      if (reads(q)) near.push_back(depth_m.at<float>(q));
    }
  }
  if (near.empty()) return std::nullopt;
  std::nth_element(near.begin(), near.begin() + static_cast<long>(near.size() / 2), near.end());
  return near[near.size() / 2];
}

}  // namespace graspose::cloth
