#include "graspose/rigid/eval/pose_overlay.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <utility>

#include "graspose/core/error.h"

namespace graspose::rigid {
namespace {

// Points closer to the camera plane than this (z in C, m) are not drawn (the header's 1 cm):
// their projections run off to infinity.
constexpr double kNearPlaneM = 0.01;
// Lines are drawn with sub-pixel precision: coordinates carry this many fractional bits.
constexpr int kShiftBits = 4;
constexpr double kShiftScale = 1 << kShiftBits;
// Lines are clipped to the image grown by this margin (px) on every side, so thick lines
// along the border still show and fixed-point coordinates cannot overflow.
constexpr double kClipMarginPx = 8.0;
// With lens distortion a straight 3D edge projects to a curve: draw it as this many pieces.
constexpr int kDistortedEdgePieces = 16;
// Projected segments shorter than this (px) are drawn as a dot.
constexpr double kDotLengthPx = 1.0;

constexpr int kBoxThickness = 2;
constexpr int kAxisThickness = 2;
constexpr int kGraspThickness = 2;
constexpr int kGraspPointRadiusPx = 4;
// Arrow head length as a fraction of the arrow (cv::arrowedLine's tipLength).
constexpr double kArrowTipFraction = 0.2;
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr double kLabelScale = 0.5;
constexpr double kGraspNameScale = 0.4;
// Gap between the box top and the label baseline (px).
constexpr int kLabelGapPx = 6;

const cv::Scalar kRed(0, 0, 255);
const cv::Scalar kGreen(0, 255, 0);
const cv::Scalar kBlue(255, 0, 0);
const cv::Scalar kWhite(255, 255, 255);
const cv::Scalar kMagenta(255, 0, 255);
const cv::Scalar kBlack(0, 0, 0);

// The 12 edges of a Box3: corners whose indices differ in one bit (see Box3::Corners()).
constexpr std::array<std::pair<int, int>, 12> kBoxEdges = {{{0, 1},
                                                            {2, 3},
                                                            {4, 5},
                                                            {6, 7},
                                                            {0, 2},
                                                            {1, 3},
                                                            {4, 6},
                                                            {5, 7},
                                                            {0, 4},
                                                            {1, 5},
                                                            {2, 6},
                                                            {3, 7}}};

// Cuts the 3D segment a-b (camera frame, m) to the part with z >= kNearPlaneM. Returns false
// if nothing is left.
bool ClipToNearPlane(Eigen::Vector3d* a, Eigen::Vector3d* b) {
  const bool a_in = a->z() >= kNearPlaneM;
  const bool b_in = b->z() >= kNearPlaneM;
  if (!a_in && !b_in) return false;
  if (a_in && b_in) return true;
  const double t = (kNearPlaneM - a->z()) / (b->z() - a->z());
  Eigen::Vector3d cut = *a + t * (*b - *a);
  // Exactly on the plane: rounding must not push it behind, where Project() drops it.
  cut.z() = kNearPlaneM;
  (a_in ? *b : *a) = cut;
  return true;
}

cv::Point ToFixedPoint(const Eigen::Vector2d& p) {
  return cv::Point(static_cast<int>(std::lround(p.x() * kShiftScale)),
                   static_cast<int>(std::lround(p.y() * kShiftScale)));
}

class Painter {
 public:
  Painter(cv::Mat& image, const camera::PinholeCamera& camera)
      : image_(image),
        camera_(camera),
        min_(-kClipMarginPx, -kClipMarginPx),
        max_(camera.width_px() - 1 + kClipMarginPx, camera.height_px() - 1 + kClipMarginPx),
        distorted_(!camera.intrinsics().distortion.IsZero()) {}

  // The pixel of a camera-frame point, or nullopt behind the near plane or for a projection
  // that is not finite.
  std::optional<Eigen::Vector2d> Project(const Eigen::Vector3d& p_C) const {
    if (!(p_C.z() >= kNearPlaneM)) return std::nullopt;
    const std::optional<Eigen::Vector2d> pixel = camera_.Project(p_C);
    if (!pixel.has_value() || !pixel->allFinite()) return std::nullopt;
    return pixel;
  }

  // True if the pixel lies inside the clipping rectangle.
  bool Inside(const Eigen::Vector2d& pixel) const {
    return pixel.x() >= min_.x() && pixel.x() <= max_.x() && pixel.y() >= min_.y() &&
           pixel.y() <= max_.y();
  }

  // Cuts the 2D segment a-b to the clipping rectangle (Liang-Barsky). Returns false if it
  // misses the rectangle.
  bool ClipToImage(Eigen::Vector2d* a, Eigen::Vector2d* b) const {
    const Eigen::Vector2d d = *b - *a;
    double t0 = 0.0, t1 = 1.0;
    for (int axis = 0; axis < 2; ++axis) {
      const double p[2] = {-d[axis], d[axis]};
      const double q[2] = {(*a)[axis] - min_[axis], max_[axis] - (*a)[axis]};
      for (int side = 0; side < 2; ++side) {
        if (p[side] == 0.0) {
          if (q[side] < 0.0) return false;
          continue;
        }
        const double t = q[side] / p[side];
        if (p[side] < 0.0) {
          t0 = std::max(t0, t);
        } else {
          t1 = std::min(t1, t);
        }
      }
    }
    if (t0 > t1) return false;
    const Eigen::Vector2d start = *a + t0 * d;
    *b = *a + t1 * d;
    *a = start;
    return true;
  }

  void Line2D(Eigen::Vector2d a, Eigen::Vector2d b, const cv::Scalar& colour, int thickness) {
    if (!ClipToImage(&a, &b)) return;
    if ((b - a).norm() < kDotLengthPx) {
      // cv::line draws nothing for a zero-length thick line; an axis pointing straight at the
      // camera should still show, as a dot.
      const int radius = std::max(1, thickness / 2) << kShiftBits;
      cv::circle(image_, ToFixedPoint(0.5 * (a + b)), radius, colour, cv::FILLED, cv::LINE_AA,
                 kShiftBits);
      return;
    }
    cv::line(image_, ToFixedPoint(a), ToFixedPoint(b), colour, thickness, cv::LINE_AA, kShiftBits);
  }

  // Draws the visible part of a 3D segment (camera frame, m).
  void Line3D(Eigen::Vector3d a_C, Eigen::Vector3d b_C, const cv::Scalar& colour, int thickness) {
    if (!ClipToNearPlane(&a_C, &b_C)) return;
    const int pieces = distorted_ ? kDistortedEdgePieces : 1;
    std::optional<Eigen::Vector2d> previous = Project(a_C);
    for (int k = 1; k <= pieces; ++k) {
      const Eigen::Vector3d p_C = a_C + (static_cast<double>(k) / pieces) * (b_C - a_C);
      const std::optional<Eigen::Vector2d> current = Project(p_C);
      if (previous.has_value() && current.has_value()) {
        Line2D(*previous, *current, colour, thickness);
      }
      previous = current;
    }
  }

  // An arrow from `tail_C` to `tip_C` (camera frame, m); the head is drawn only when the tip
  // is visible and on the image.
  void Arrow3D(Eigen::Vector3d tail_C, Eigen::Vector3d tip_C, const cv::Scalar& colour,
               int thickness) {
    const bool tip_in_front = tip_C.z() >= kNearPlaneM;
    if (!ClipToNearPlane(&tail_C, &tip_C)) return;
    const std::optional<Eigen::Vector2d> tail = Project(tail_C);
    const std::optional<Eigen::Vector2d> tip = Project(tip_C);
    if (!tail.has_value() || !tip.has_value()) return;
    Eigen::Vector2d a = *tail, b = *tip;
    if (!ClipToImage(&a, &b)) return;
    if (tip_in_front && b == *tip) {
      // The head's size follows the whole projected arrow, not the clipped part.
      const double full = (*tip - *tail).norm();
      const double clipped = (b - a).norm();
      const double tip_fraction = clipped > 0.0 ? kArrowTipFraction * full / clipped : 0.0;
      cv::arrowedLine(image_, ToFixedPoint(a), ToFixedPoint(b), colour, thickness, cv::LINE_AA,
                      kShiftBits, std::min(tip_fraction, 1.0));
    } else {
      cv::line(image_, ToFixedPoint(a), ToFixedPoint(b), colour, thickness, cv::LINE_AA,
               kShiftBits);
    }
  }

  // Text with its baseline's left end at `origin` (px), nudged inside the image; a dark
  // outline keeps it legible on any background.
  void Text(const std::string& text, Eigen::Vector2d origin, double scale,
            const cv::Scalar& colour) {
    int baseline = 0;
    const cv::Size size = cv::getTextSize(text, kFont, scale, 1, &baseline);
    const double max_x = std::max(0.0, static_cast<double>(image_.cols - size.width - 1));
    const double max_y = std::max(static_cast<double>(size.height + 1),
                                  static_cast<double>(image_.rows - baseline - 1));
    origin.x() = std::clamp(origin.x(), 0.0, max_x);
    origin.y() = std::clamp(origin.y(), static_cast<double>(size.height + 1), max_y);
    const cv::Point at(static_cast<int>(std::lround(origin.x())),
                       static_cast<int>(std::lround(origin.y())));
    cv::putText(image_, text, at, kFont, scale, kBlack, 3, cv::LINE_AA);
    cv::putText(image_, text, at, kFont, scale, colour, 1, cv::LINE_AA);
  }

  int width() const { return image_.cols; }
  int height() const { return image_.rows; }

 private:
  cv::Mat& image_;
  const camera::PinholeCamera& camera_;
  Eigen::Vector2d min_;
  Eigen::Vector2d max_;
  bool distorted_;
};

// The detection box as a 1 px rectangle on its outermost pixels. Box2 coordinates start at the
// top-left corner of the top-left pixel, so pixel column c spans [c, c + 1) in them.
void DrawDetectionBox(cv::Mat& image, const geometry::Box2& box) {
  if (box.IsEmpty()) return;
  const geometry::Box2 clipped = box.Clip(image.cols, image.rows);
  if (clipped.IsEmpty()) return;
  const auto first = [](double edge) { return static_cast<int>(std::floor(edge)); };
  const auto last = [](double edge) { return static_cast<int>(std::ceil(edge)) - 1; };
  const int left = first(clipped.x_min), top = first(clipped.y_min);
  const int right = std::max(left, last(clipped.x_max)),
            bottom = std::max(top, last(clipped.y_max));
  cv::rectangle(image, cv::Point(left, top), cv::Point(right, bottom), kWhite, 1, cv::LINE_8);
}

}  // namespace

void DrawPoseOverlay(cv::Mat& image, const camera::PinholeCamera& camera,
                     const PoseOverlayItem& item) {
  GRASPOSE_CHECK_ARG(image.type() == CV_8UC3 && image.cols == camera.width_px() &&
                         image.rows == camera.height_px(),
                     "DrawPoseOverlay: the image must be CV_8UC3 of the camera's size "
                         << camera.width_px() << " x " << camera.height_px() << " px; got type "
                         << image.type() << " (CV_8UC3 is " << CV_8UC3 << ") and size "
                         << image.cols << " x " << image.rows);
  item.box_O.ValidateOrThrow();
  GRASPOSE_CHECK_ARG(
      std::isfinite(item.axis_length_m) && item.axis_length_m >= 0.0,
      "DrawPoseOverlay: axis_length_m (" << item.axis_length_m << ") must be finite and >= 0");
  Painter painter(image, camera);

  DrawDetectionBox(image, item.detection_box);

  const Eigen::Matrix<double, 3, 8> corners_C = item.X_CO.TransformPoints(item.box_O.Corners());
  for (const auto& [a, b] : kBoxEdges) {
    painter.Line3D(corners_C.col(a), corners_C.col(b), item.box_colour, kBoxThickness);
  }

  const double axis_length_m =
      item.axis_length_m > 0.0 ? item.axis_length_m : 0.5 * item.box_O.Diameter();
  if (axis_length_m > 0.0) {
    const Eigen::Vector3d& p_CO = item.X_CO.translation();
    const std::array<cv::Scalar, 3> axis_colours = {kRed, kGreen, kBlue};
    for (int axis = 0; axis < 3; ++axis) {
      const Eigen::Vector3d end_C = p_CO + axis_length_m * item.X_CO.rotation().col(axis);
      painter.Line3D(p_CO, end_C, axis_colours[axis], kAxisThickness);
    }
  }

  for (const GraspPose& grasp : item.grasps) {
    painter.Arrow3D(grasp.p_CPregrasp, grasp.p_CG, kMagenta, kGraspThickness);
    const std::optional<Eigen::Vector2d> point = painter.Project(grasp.p_CG);
    if (!point.has_value() || !painter.Inside(*point)) continue;
    cv::circle(image, ToFixedPoint(*point), kGraspPointRadiusPx << kShiftBits, kMagenta, cv::FILLED,
               cv::LINE_AA, kShiftBits);
    if (!grasp.name.empty()) {
      painter.Text(grasp.name, *point + Eigen::Vector2d(kGraspPointRadiusPx + 2, -2.0),
                   kGraspNameScale, kMagenta);
    }
  }

  if (item.label.empty()) return;
  // Above the projected box (its visible corners), else above the detection box; no label for
  // an object that is nowhere on the image.
  Eigen::Vector2d low = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector2d high = -low;
  bool any_corner = false;
  for (int k = 0; k < 8; ++k) {
    const std::optional<Eigen::Vector2d> pixel = painter.Project(corners_C.col(k));
    if (!pixel.has_value()) continue;
    low = low.cwiseMin(*pixel);
    high = high.cwiseMax(*pixel);
    any_corner = true;
  }
  if (!any_corner && !item.detection_box.IsEmpty()) {
    low = Eigen::Vector2d(item.detection_box.x_min, item.detection_box.y_min);
    high = Eigen::Vector2d(item.detection_box.x_max, item.detection_box.y_max);
    any_corner = true;
  }
  const bool on_image = any_corner && high.x() >= 0.0 && high.y() >= 0.0 &&
                        low.x() <= painter.width() - 1 && low.y() <= painter.height() - 1;
  if (!on_image) return;
  painter.Text(item.label, Eigen::Vector2d(low.x(), low.y() - kLabelGapPx), kLabelScale,
               item.box_colour);
}

}  // namespace graspose::rigid
