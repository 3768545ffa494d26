// The edges of a hanging cloth in a depth image (thesis 4.2.4.1): keep the pixels within
// Z_EE +- gamma of the holding gripper's depth, then run Canny on the kept depth; the edge
// pixels form the set V_d that the local and global detectors classify.
//
// Input: a depth image as a Kinect gives it (CV_16UC1, mm, 0 = no reading) or the renderer's
// (CV_32FC1, m). Depth is normalised before Canny by the band (0 at Z_EE - gamma, 255 at
// Z_EE + gamma, pixels outside the band 255), so the same thresholds work at any distance.
#pragma once

#include <opencv2/core.hpp>
#include <optional>
#include <vector>

namespace graspose::cloth {

struct DepthEdgeConfig {
  /// Half-width gamma of the depth band around the holding gripper (m), in (0, 2].
  double band_half_width_m = 0.25;
  /// Canny thresholds on the normalised depth (grey levels), 0 < low <= high <= 1000.
  double canny_low = 20.0;
  double canny_high = 60.0;
  /// Smallest connected part of the band kept (px), >= 0: specks of noise are dropped.
  int min_component_px = 50;

  /// Throws std::invalid_argument naming the field and value when one is out of range.
  void ValidateOrThrow() const;
};

/// Names every field for the config archives (io/config_archive.h).
template <typename Archive>
void Serialize(Archive& archive, DepthEdgeConfig& config);

/// The cloth's depth and edges.
struct DepthEdges {
  /// CV_8UC1, 255 on the pixels kept by the band (the cloth).
  cv::Mat band;
  /// CV_8UC1, 255 on the edge pixels V_d.
  cv::Mat edges;
  /// V_d as points (x = column, y = row), row-major order.
  std::vector<cv::Point> pixels;
};

/// The band and edges of `depth` around depth `z_ee_m` (the holding gripper's depth in the
/// camera, m). Throws std::invalid_argument naming the problem for an empty image, a type other
/// than CV_16UC1 / CV_32FC1 (an 8-bit or colour image is not depth), depth that is all zero or
/// not finite, an empty band ("no cloth within ... of the gripper's depth"), or no edges.
DepthEdges ExtractDepthEdges(const cv::Mat& depth, double z_ee_m, const DepthEdgeConfig& config);

/// The depth (m) read at `pixel` of `depth_m` (CV_32FC1, m, 0 = no reading): its own reading
/// when it has one, else the median of the readings within `radius_px` (a square). With a
/// `band` (CV_8UC1, same size) only the band's pixels count. Empty when none reads.
std::optional<double> DepthAt(const cv::Mat& depth_m, cv::Point pixel, int radius_px,
                              const cv::Mat& band = cv::Mat());

/// Depth in metres (CV_32FC1) from a sensor image (CV_16UC1 mm) or a metric one (CV_32FC1,
/// returned as is). Throws std::invalid_argument for other types.
cv::Mat DepthInMetres(const cv::Mat& depth);

}  // namespace graspose::cloth
