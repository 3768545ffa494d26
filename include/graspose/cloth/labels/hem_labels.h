// Physical-edge labels (thesis 3.3.2 and 4.2.4.1). A physical edge is the cloth's hem; any
// other depth edge (a fold) is non-physical.
//  - Colour labels, as the thesis makes them: the hem is painted (cloth_texture.h), colour
//    segmentation of the RGB image finds it, and an edge pixel of V_d is physical when a hem
//    pixel lies within label_radius_px. RGB is used for labels only.
//  - Exact labels, from the simulator: the border particles' loop, projected into the camera
//    and kept where it is visible (its depth within depth_tolerance_m of the rendered depth),
//    drawn thick_px wide; an edge pixel is physical when it lies on that drawing.
// Both give CV_8UC1 label images: 255 on physical edge pixels, 0 elsewhere (a subset of V_d).
#pragma once

#include <Eigen/Core>
#include <array>
#include <opencv2/core.hpp>

#include "graspose/camera/pinhole_camera.h"
#include "graspose/geometry/rigid_transform.h"

namespace graspose::cloth {

/// How colour segmentation finds the hem.
struct HemColourConfig {
  /// Largest hue difference from the hem colour (deg), in (0, 90].
  double hue_tolerance_deg = 20.0;
  /// Least saturation and value of a hem pixel, each in [0, 1].
  double min_saturation = 0.35;
  double min_value = 0.12;
  /// An edge pixel is physical when a hem pixel lies within this radius (px), in [0, 20].
  int label_radius_px = 2;

  /// Throws std::invalid_argument naming the field and value when one is out of range.
  void ValidateOrThrow() const;
};

/// CV_8UC1, 255 where the BGR image `rgb` shows the hem colour `hem_rgb` (r, g, b in [0, 1]).
/// Throws std::invalid_argument for an image that is not CV_8UC3 or a grey hem colour (a hue
/// is needed).
cv::Mat SegmentHemColour(const cv::Mat& rgb, const std::array<double, 3>& hem_rgb,
                         const HemColourConfig& config);

/// The edge pixels of `edges` (CV_8UC1) within `radius_px` of a pixel of `hem` (CV_8UC1).
cv::Mat LabelEdgesNear(const cv::Mat& edges, const cv::Mat& hem, int radius_px);

/// How the exact labels are drawn.
struct ExactHemConfig {
  /// A border point is visible when its depth is within this of the rendered depth (m), > 0.
  double depth_tolerance_m = 0.012;
  /// Width of the drawn border (px), in [1, 15].
  int thick_px = 5;
  /// Samples per pixel along the border, in [1, 10].
  int samples_per_px = 2;
};

/// CV_8UC1, 255 on the visible part of the closed loop `border_W` (3 x N points in W), seen by
/// `camera` at X_WC, with `depth_m` (CV_32FC1, the rendered depth) for the visibility test.
cv::Mat ExactHemMask(const Eigen::Matrix3Xd& border_W, const camera::PinholeCamera& camera,
                     const geometry::RigidTransform& X_WC, const cv::Mat& depth_m,
                     const ExactHemConfig& config);

/// How two label images agree on the physical pixels.
struct LabelAgreement {
  int first = 0;   ///< physical pixels in the first image
  int second = 0;  ///< in the second
  int both = 0;    ///< in both
  /// both / (first + second - both); 1 when neither has any.
  double iou = 1.0;
};
LabelAgreement CompareLabels(const cv::Mat& first, const cv::Mat& second);

}  // namespace graspose::cloth
