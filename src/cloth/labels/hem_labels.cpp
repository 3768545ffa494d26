#include "graspose/cloth/labels/hem_labels.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "graspose/core/error.h"

namespace graspose::cloth {

void HemColourConfig::ValidateOrThrow() const {
  GRASPOSE_CHECK_ARG(
      hue_tolerance_deg > 0.0 && hue_tolerance_deg <= 90.0,
      "HemColourConfig: hue_tolerance_deg (" << hue_tolerance_deg << ") must be in (0, 90]");
  GRASPOSE_CHECK_ARG(
      min_saturation >= 0.0 && min_saturation <= 1.0 && min_value >= 0.0 && min_value <= 1.0,
      "HemColourConfig: min_saturation and min_value must be in [0, 1]");
  GRASPOSE_CHECK_ARG(
      label_radius_px >= 0 && label_radius_px <= 20,
      "HemColourConfig: label_radius_px (" << label_radius_px << ") must be in [0, 20]");
}

cv::Mat SegmentHemColour(const cv::Mat& rgb, const std::array<double, 3>& hem_rgb,
                         const HemColourConfig& config) {
  config.ValidateOrThrow();
  GRASPOSE_CHECK_ARG(rgb.type() == CV_8UC3 && !rgb.empty(),
                     "SegmentHemColour: the colour image must be a non-empty CV_8UC3 image");
  // The hem colour's hue (OpenCV's float HSV: H in [0, 360), S and V in [0, 1]).
  cv::Mat hem_pixel(1, 1, CV_32FC3, cv::Scalar(hem_rgb[2], hem_rgb[1], hem_rgb[0]));
  cv::Mat hem_hsv;
  cv::cvtColor(hem_pixel, hem_hsv, cv::COLOR_BGR2HSV);
  const cv::Vec3f hem = hem_hsv.at<cv::Vec3f>(0, 0);
  GRASPOSE_CHECK_ARG(hem[1] > 0.2f, "SegmentHemColour: the hem colour ("
                                        << hem_rgb[0] << ", " << hem_rgb[1] << ", " << hem_rgb[2]
                                        << ") is too grey to be found by its hue");
  cv::Mat image, hsv;
  rgb.convertTo(image, CV_32FC3, 1.0 / 255.0);
  cv::cvtColor(image, hsv, cv::COLOR_BGR2HSV);
  cv::Mat mask = cv::Mat::zeros(rgb.size(), CV_8UC1);
  for (int r = 0; r < hsv.rows; ++r) {
    for (int c = 0; c < hsv.cols; ++c) {
      const cv::Vec3f& p = hsv.at<cv::Vec3f>(r, c);
      double dh = std::abs(p[0] - hem[0]);
      dh = std::min(dh, 360.0 - dh);
      if (dh <= config.hue_tolerance_deg && p[1] >= config.min_saturation &&
          p[2] >= config.min_value) {
        mask.at<uint8_t>(r, c) = 255;
      }
    }
  }
  return mask;
}

cv::Mat LabelEdgesNear(const cv::Mat& edges, const cv::Mat& hem, int radius_px) {
  GRASPOSE_CHECK_ARG(edges.type() == CV_8UC1 && hem.type() == CV_8UC1 && edges.size() == hem.size(),
                     "LabelEdgesNear: edges and hem must be CV_8UC1 images of one size");
  GRASPOSE_CHECK_ARG(radius_px >= 0, "LabelEdgesNear: radius_px must be >= 0");
  cv::Mat near = hem;
  if (radius_px > 0) {
    cv::dilate(hem, near,
               cv::getStructuringElement(cv::MORPH_ELLIPSE,
                                         cv::Size(2 * radius_px + 1, 2 * radius_px + 1)));
  }
  return edges & near;
}

cv::Mat ExactHemMask(const Eigen::Matrix3Xd& border_W, const camera::PinholeCamera& camera,
                     const geometry::RigidTransform& X_WC, const cv::Mat& depth_m,
                     const ExactHemConfig& config) {
  GRASPOSE_CHECK_ARG(border_W.cols() >= 3, "ExactHemMask: the border needs at least 3 points");
  GRASPOSE_CHECK_ARG(depth_m.type() == CV_32FC1 && depth_m.cols == camera.intrinsics().width_px &&
                         depth_m.rows == camera.intrinsics().height_px,
                     "ExactHemMask: depth must be CV_32FC1 of the camera's size");
  GRASPOSE_CHECK_ARG(config.depth_tolerance_m > 0.0 && config.thick_px >= 1 &&
                         config.thick_px <= 15 && config.samples_per_px >= 1 &&
                         config.samples_per_px <= 10,
                     "ExactHemMask: bad config");
  const geometry::RigidTransform X_CW = X_WC.inverse();
  cv::Mat visible = cv::Mat::zeros(depth_m.size(), CV_8UC1);
  const Eigen::Index n = border_W.cols();
  for (Eigen::Index k = 0; k < n; ++k) {
    const Eigen::Vector3d a = X_CW * Eigen::Vector3d(border_W.col(k));
    const Eigen::Vector3d b = X_CW * Eigen::Vector3d(border_W.col((k + 1) % n));
    if (a.z() <= 0.0 || b.z() <= 0.0) continue;
    const std::optional<Eigen::Vector2d> pa = camera.Project(a);
    const std::optional<Eigen::Vector2d> pb = camera.Project(b);
    if (!pa || !pb) continue;
    const int samples =
        std::max(2, static_cast<int>(std::ceil((*pb - *pa).norm() * config.samples_per_px)) + 1);
    for (int s = 0; s < samples; ++s) {
      const double t = static_cast<double>(s) / (samples - 1);
      const Eigen::Vector3d q = (1.0 - t) * a + t * b;
      const std::optional<Eigen::Vector2d> pixel = camera.Project(q);
      if (!pixel) continue;
      const int c = static_cast<int>(std::lround(pixel->x()));
      const int r = static_cast<int>(std::lround(pixel->y()));
      if (r < 0 || r >= depth_m.rows || c < 0 || c >= depth_m.cols) continue;
      // Visible unless something nearer covers it (within a pixel, for the skin's thickness).
      bool seen = false;
      for (int dr = -1; dr <= 1 && !seen; ++dr) {
        for (int dc = -1; dc <= 1 && !seen; ++dc) {
          const int rr = r + dr, cc = c + dc;
          if (rr < 0 || rr >= depth_m.rows || cc < 0 || cc >= depth_m.cols) continue;
          const float z = depth_m.at<float>(rr, cc);
          if (z > 0.0f && q.z() <= z + config.depth_tolerance_m) seen = true;
        }
      }
      if (seen) visible.at<uint8_t>(r, c) = 255;
    }
  }
  if (config.thick_px > 1) {
    cv::dilate(
        visible, visible,
        cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(config.thick_px, config.thick_px)));
  }
  return visible;
}

LabelAgreement CompareLabels(const cv::Mat& first, const cv::Mat& second) {
  GRASPOSE_CHECK_ARG(
      first.type() == CV_8UC1 && second.type() == CV_8UC1 && first.size() == second.size(),
      "CompareLabels: labels must be CV_8UC1 images of one size");
  LabelAgreement out;
  out.first = cv::countNonZero(first);
  out.second = cv::countNonZero(second);
  out.both = cv::countNonZero(first & second);
  const int any = out.first + out.second - out.both;
  out.iou = any == 0 ? 1.0 : static_cast<double>(out.both) / any;
  return out;
}

}  // namespace graspose::cloth
