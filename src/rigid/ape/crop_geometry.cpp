#include "graspose/rigid/ape/crop_geometry.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <optional>

#include "graspose/core/error.h"

namespace graspose::rigid {

cv::Mat BoxMask(cv::Size size, const geometry::Box2& box) {
  cv::Mat mask(size, CV_8UC1, cv::Scalar(0));
  const int x0 = std::max(0, static_cast<int>(std::floor(box.x_min)));
  const int y0 = std::max(0, static_cast<int>(std::floor(box.y_min)));
  const int x1 = std::min(size.width, static_cast<int>(std::ceil(box.x_max)));
  const int y1 = std::min(size.height, static_cast<int>(std::ceil(box.y_max)));
  if (x1 > x0 && y1 > y0) mask(cv::Rect(x0, y0, x1 - x0, y1 - y0)).setTo(255);
  return mask;
}

cv::Mat MaskOutsideCropBox(const cv::Mat& crop, const geometry::Box2& box_in_crop) {
  cv::Mat masked = cv::Mat::zeros(crop.size(), crop.type());
  crop.copyTo(masked, BoxMask(crop.size(), box_in_crop));
  return masked;
}

Eigen::Vector2d CropWindow::ImageToCrop(const Eigen::Vector2d& image_px, int crop_size) const {
  const double scale = crop_size / side_px;
  const Eigen::Vector2d corner = centre_px - Eigen::Vector2d::Constant(0.5 * side_px);
  return (image_px - corner) * scale - Eigen::Vector2d::Constant(0.5);
}

Eigen::Vector2d CropWindow::CropToImage(const Eigen::Vector2d& crop_px, int crop_size) const {
  const double scale = side_px / crop_size;
  const Eigen::Vector2d corner = centre_px - Eigen::Vector2d::Constant(0.5 * side_px);
  return corner + (crop_px + Eigen::Vector2d::Constant(0.5)) * scale;
}

geometry::Box2 CropWindow::BoxToCrop(const geometry::Box2& image_box, int crop_size) const {
  const Eigen::Vector2d half = Eigen::Vector2d::Constant(0.5);
  const Eigen::Vector2d a =
      ImageToCrop(Eigen::Vector2d(image_box.x_min, image_box.y_min) - half, crop_size) + half;
  const Eigen::Vector2d b =
      ImageToCrop(Eigen::Vector2d(image_box.x_max, image_box.y_max) - half, crop_size) + half;
  return geometry::Box2{a.x(), a.y(), b.x(), b.y()};
}

geometry::Box2 CropWindow::BoxToImage(const geometry::Box2& crop_box, int crop_size) const {
  const Eigen::Vector2d half = Eigen::Vector2d::Constant(0.5);
  const Eigen::Vector2d a =
      CropToImage(Eigen::Vector2d(crop_box.x_min, crop_box.y_min) - half, crop_size) + half;
  const Eigen::Vector2d b =
      CropToImage(Eigen::Vector2d(crop_box.x_max, crop_box.y_max) - half, crop_size) + half;
  return geometry::Box2{a.x(), a.y(), b.x(), b.y()};
}

CropWindow CropAroundBox(const geometry::Box2& box, double context) {
  GRASPOSE_CHECK_ARG(!box.IsEmpty(), "CropAroundBox: the box is empty");
  GRASPOSE_CHECK_ARG(std::isfinite(context) && context > 0.0,
                     "CropAroundBox: context (" << context << ") must be positive");
  CropWindow window;
  window.centre_px = box.Centre();
  window.side_px = context * std::max(box.Width(), box.Height());
  return window;
}

CropWindow RoundToPixels(const CropWindow& window) {
  const double side = std::max(1.0, std::round(window.side_px));
  // The first covered pixel column (row): its left edge is at left - 0.5.
  const double left = std::round(window.centre_px.x() - 0.5 * side + 0.5);
  const double top = std::round(window.centre_px.y() - 0.5 * side + 0.5);
  CropWindow rounded;
  rounded.side_px = side;
  rounded.centre_px = Eigen::Vector2d(left - 0.5 + 0.5 * side, top - 0.5 + 0.5 * side);
  return rounded;
}

cv::Mat ResizeRegion(const cv::Mat& image, const cv::Rect& region, cv::Size size, bool nearest) {
  GRASPOSE_CHECK_ARG(!image.empty(), "ResizeRegion: the image is empty");
  GRASPOSE_CHECK_ARG(
      region.width >= 1 && region.height >= 1 && size.width >= 1 && size.height >= 1,
      "ResizeRegion: region " << region << " and size " << size << " must be non-empty");
  const cv::Rect inside = region & cv::Rect(0, 0, image.cols, image.rows);
  cv::Mat patch(region.size(), image.type(), cv::Scalar::all(0));
  if (inside.area() > 0) {
    image(inside).copyTo(
        patch(cv::Rect(inside.x - region.x, inside.y - region.y, inside.width, inside.height)));
  }
  if (patch.size() == size) return patch;
  int interpolation = cv::INTER_LINEAR;
  if (nearest) {
    interpolation = cv::INTER_NEAREST;
  } else if (size.width < region.width && size.height < region.height) {
    interpolation = cv::INTER_AREA;
  }
  cv::Mat resized;
  cv::resize(patch, resized, size, 0, 0, interpolation);
  return resized;
}

cv::Mat CropImage(const cv::Mat& image, const CropWindow& window, int crop_size, bool nearest) {
  const CropWindow rounded = RoundToPixels(window);
  const int side = static_cast<int>(rounded.side_px);
  const int left = static_cast<int>(std::lround(rounded.centre_px.x() + 0.5 - 0.5 * side));
  const int top = static_cast<int>(std::lround(rounded.centre_px.y() + 0.5 - 0.5 * side));
  return ResizeRegion(image, cv::Rect(left, top, side, side), cv::Size(crop_size, crop_size),
                      nearest);
}

cv::Mat MaskOutsideBox(const cv::Mat& crop, const CropWindow& window, const geometry::Box2& box) {
  return MaskOutsideCropBox(crop, window.BoxToCrop(box, crop.cols));
}

Eigen::Vector2d ImageToRegion(const Eigen::Vector2d& image_px, const cv::Rect& region,
                              cv::Size size) {
  return Eigen::Vector2d((image_px.x() - region.x + 0.5) * size.width / region.width - 0.5,
                         (image_px.y() - region.y + 0.5) * size.height / region.height - 0.5);
}

Eigen::Vector2d RegionToImage(const Eigen::Vector2d& region_px, const cv::Rect& region,
                              cv::Size size) {
  return Eigen::Vector2d((region_px.x() + 0.5) * region.width / size.width - 0.5 + region.x,
                         (region_px.y() + 0.5) * region.height / size.height - 0.5 + region.y);
}

namespace {

double MeanFocal(const camera::Intrinsics& K) { return std::sqrt(K.fx * K.fy); }

}  // namespace

double NormalisedDepth(double tz_m, const CropWindow& window, const camera::Intrinsics& K,
                       double diameter_m) {
  return tz_m * window.side_px / MeanFocal(K) / diameter_m;
}

double DepthFromNormalised(double normalised, const CropWindow& window, const camera::Intrinsics& K,
                           double diameter_m) {
  return normalised * diameter_m * MeanFocal(K) / window.side_px;
}

CropWindow CropAtDepth(const Eigen::Vector2d& centre_px, double tz_m, const camera::Intrinsics& K,
                       double diameter_m, double context) {
  GRASPOSE_CHECK_ARG(std::isfinite(tz_m) && tz_m > 0.0,
                     "CropAtDepth: the depth (" << tz_m << " m) must be positive");
  GRASPOSE_CHECK_ARG(
      std::isfinite(diameter_m) && diameter_m > 0.0 && std::isfinite(context) && context > 0.0,
      "CropAtDepth: diameter_m (" << diameter_m << ") and context (" << context
                                  << ") must be positive");
  // Bounded, so that a wildly wrong depth cannot ask for an enormous crop.
  const double limit = 4.0 * std::max(K.width_px, K.height_px);
  CropWindow window;
  window.centre_px = centre_px;
  window.side_px = std::clamp(context * diameter_m * MeanFocal(K) / tz_m, 4.0, limit);
  return window;
}

cv::Mat MaskOutsideDisc(const cv::Mat& crop, double radius_px) {
  cv::Mat disc = cv::Mat::zeros(crop.size(), CV_8U);
  // Pixel (x, y) is kept when its centre lies within radius_px of the crop's centre.
  const double cx = 0.5 * (crop.cols - 1), cy = 0.5 * (crop.rows - 1);
  for (int y = 0; y < crop.rows; ++y) {
    uint8_t* row = disc.ptr<uint8_t>(y);
    for (int x = 0; x < crop.cols; ++x) {
      const double dx = x - cx, dy = y - cy;
      row[x] = dx * dx + dy * dy <= radius_px * radius_px ? 255 : 0;
    }
  }
  cv::Mat masked = cv::Mat::zeros(crop.size(), crop.type());
  crop.copyTo(masked, disc);
  return masked;
}

Eigen::Matrix3d ViewingRayRotation(const camera::PinholeCamera& camera,
                                   const Eigen::Vector2d& pixel) {
  const Eigen::Vector3d ray = camera.Unproject(pixel).normalized();
  return Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), ray).toRotationMatrix();
}

Eigen::Matrix3d RotationTarget(RotationFrame frame, const Eigen::Matrix3d& R_CO,
                               const camera::PinholeCamera& camera,
                               const Eigen::Vector2d& crop_centre_px) {
  if (frame == RotationFrame::kCamera) return R_CO;
  return ViewingRayRotation(camera, crop_centre_px).transpose() * R_CO;
}

Eigen::Matrix3d RotationFromTarget(RotationFrame frame, const Eigen::Matrix3d& R_target,
                                   const camera::PinholeCamera& camera,
                                   const Eigen::Vector2d& crop_centre_px) {
  if (frame == RotationFrame::kCamera) return R_target;
  return ViewingRayRotation(camera, crop_centre_px) * R_target;
}

Eigen::Vector2d InputToHeatmapPixels(const Eigen::Vector2d& xy) {
  return (xy + Eigen::Vector2d::Constant(0.5)) / 4.0 - Eigen::Vector2d::Constant(0.5);
}

Eigen::Vector2d HeatmapToInputPixels(const Eigen::Vector2d& xy) {
  return (xy + Eigen::Vector2d::Constant(0.5)) * 4.0 - Eigen::Vector2d::Constant(0.5);
}

Eigen::Vector4d EncodeCropBox(const geometry::Box2& box_in_crop, int crop_size) {
  const double side = static_cast<double>(crop_size);
  return Eigen::Vector4d((0.5 * (box_in_crop.x_min + box_in_crop.x_max) - 0.5 * side) / side,
                         (0.5 * (box_in_crop.y_min + box_in_crop.y_max) - 0.5 * side) / side,
                         box_in_crop.Width() / side, box_in_crop.Height() / side);
}

geometry::Box2 DecodeCropBox(const Eigen::Vector4d& encoded, int crop_size) {
  const double side = static_cast<double>(crop_size);
  const double cx = (encoded[0] + 0.5) * side;
  const double cy = (encoded[1] + 0.5) * side;
  const double w = std::max(encoded[2], 1.0 / 64.0) * side;
  const double h = std::max(encoded[3], 1.0 / 64.0) * side;
  return geometry::Box2{cx - 0.5 * w, cy - 0.5 * h, cx + 0.5 * w, cy + 0.5 * h};
}

geometry::Box2 ProjectedBox(const camera::PinholeCamera& camera, const geometry::Box3& box_O,
                            const geometry::RigidTransform& X_CO) {
  const Eigen::Matrix<double, 3, 8> corners_O = box_O.Corners();
  Eigen::Matrix2Xd pixels(2, 8);
  for (int i = 0; i < 8; ++i) {
    const std::optional<Eigen::Vector2d> pixel = camera.Project(X_CO * corners_O.col(i));
    if (!pixel.has_value()) return {};
    pixels.col(i) = *pixel;
  }
  return geometry::Box2::Bound(pixels).Clip(camera.width_px(), camera.height_px());
}

std::optional<double> DepthFromBox(const camera::PinholeCamera& camera, const Eigen::Matrix3d& R_CO,
                                   const geometry::Box3& box_O, const Eigen::Vector3d& anchor_O,
                                   const Eigen::Vector2d& anchor_px, const geometry::Box2& box,
                                   double tz_min, double tz_max) {
  GRASPOSE_CHECK_ARG(tz_min > 0.0 && tz_max > tz_min && std::isfinite(tz_max),
                     "DepthFromBox: the range [" << tz_min << ", " << tz_max
                                                 << "] must be positive and increasing");
  // The projection is clipped to the image, so the box is too.
  const geometry::Box2 target = box.Clip(camera.width_px(), camera.height_px());
  if (target.IsEmpty()) return std::nullopt;
  const Eigen::Vector3d ray = camera.Unproject(anchor_px);  // z = 1
  const Eigen::Vector3d turned_anchor = R_CO * anchor_O;
  // The mismatch at depth exp(s); infinite where a corner is behind the camera.
  const auto mismatch = [&](double s) {
    const double tz = std::exp(s);
    const geometry::RigidTransform X_CO(R_CO, tz * ray - turned_anchor, 1e-6);
    const geometry::Box2 seen = ProjectedBox(camera, box_O, X_CO);
    if (seen.IsEmpty() || seen.Width() <= 0.0 || seen.Height() <= 0.0) {
      return std::numeric_limits<double>::infinity();
    }
    const double dw = std::log(seen.Width() / target.Width());
    const double dh = std::log(seen.Height() / target.Height());
    return dw * dw + dh * dh;
  };
  // A scan over log depth (clipping at the image border makes the mismatch flat or bumpy
  // there), then golden-section search around the best sample.
  constexpr int kSamples = 48;
  const double lo = std::log(tz_min), hi = std::log(tz_max);
  const double step = (hi - lo) / (kSamples - 1);
  int best = -1;
  double best_value = std::numeric_limits<double>::infinity();
  for (int i = 0; i < kSamples; ++i) {
    const double value = mismatch(lo + step * i);
    if (value < best_value) {
      best_value = value;
      best = i;
    }
  }
  if (best < 0) return std::nullopt;
  double a = lo + step * std::max(0, best - 1), b = lo + step * std::min(kSamples - 1, best + 1);
  const double ratio = 0.5 * (std::sqrt(5.0) - 1.0);
  double c = b - ratio * (b - a), d = a + ratio * (b - a);
  double fc = mismatch(c), fd = mismatch(d);
  for (int iteration = 0; iteration < 40; ++iteration) {
    if (fc < fd) {
      b = d;
      d = c;
      fd = fc;
      c = b - ratio * (b - a);
      fc = mismatch(c);
    } else {
      a = c;
      c = d;
      fc = fd;
      d = a + ratio * (b - a);
      fd = mismatch(d);
    }
  }
  const double s = 0.5 * (a + b);
  return std::isfinite(mismatch(s)) ? std::optional<double>(std::exp(s)) : std::nullopt;
}

}  // namespace graspose::rigid
