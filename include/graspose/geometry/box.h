// Boxes: an axis-aligned 3D box in an object frame (Box3, metres) and an axis-aligned 2D box
// in an image (Box2, pixels).
//
// Conventions:
//  - Box3 is expressed in the object frame O (hence min_O, max_O). The thesis places the object
//    origin at the contact point: the centre of the box's bottom face, with x along the width W,
//    y along the length L and z up along the height H (BoxOrigin::kBottomCentre).
//  - Box2 uses continuous pixel coordinates (x right, y down, origin at the top-left corner of
//    the top-left pixel), so a box covering pixels 0..9 in x is [0, 10) and has width 10.
#pragma once

#include <Eigen/Core>

namespace graspose::geometry {

/// Where FromDimensions() puts the object origin O relative to the box.
enum class BoxOrigin {
  kBottomCentre,  ///< Centre of the bottom face (thesis contact point): z in [0, H].
  kCentre,        ///< Centre of the box (BOP models): z in [-H/2, H/2].
};

/// An axis-aligned box in the object frame O (m). Valid when every entry is finite and
/// min_O <= max_O on every axis (see ValidateOrThrow()).
struct Box3 {
  /// The corner with the smallest coordinates (m, frame O).
  Eigen::Vector3d min_O = Eigen::Vector3d::Zero();
  /// The corner with the largest coordinates (m, frame O).
  Eigen::Vector3d max_O = Eigen::Vector3d::Zero();

  /// Throws std::invalid_argument, naming the axis and values, if an entry is not finite or
  /// min_O exceeds max_O on some axis.
  void ValidateOrThrow() const;
  /// Edge lengths (x, y, z) = max_O - min_O (m).
  Eigen::Vector3d Size() const { return max_O - min_O; }
  /// The centre (m, frame O).
  Eigen::Vector3d Centre() const { return 0.5 * (min_O + max_O); }
  /// The 8 corners as columns (m, frame O), in a fixed order: bit b of the column index i
  /// (b = 0 for x, 1 for y, 2 for z) picks max_O (bit set) over min_O (bit clear) on that axis.
  /// So column 0 is min_O, column 7 is max_O, column 1 is (max x, min y, min z).
  Eigen::Matrix<double, 3, 8> Corners() const;
  /// The length of the space diagonal (m): the largest distance between two points of the box.
  /// It bounds the diameter of any object inside the box from above.
  double Diameter() const { return Size().norm(); }

  /// The box of width `width_m` (x), length `length_m` (y) and height `height_m` (z), centred
  /// on O in x and y, placed in z according to `origin` (default: the thesis contact point at
  /// the centre of the bottom face, so z runs from 0 up to H). Throws std::invalid_argument,
  /// naming the dimension and value, unless every size is finite and positive.
  static Box3 FromDimensions(double width_m, double length_m, double height_m,
                             BoxOrigin origin = BoxOrigin::kBottomCentre);
};

/// An axis-aligned box in an image (pixels, continuous coordinates, see the file comment).
/// Empty when x_max <= x_min or y_max <= y_min.
struct Box2 {
  /// Left edge (px).
  double x_min = 0.0;
  /// Top edge (px).
  double y_min = 0.0;
  /// Right edge (px).
  double x_max = 0.0;
  /// Bottom edge (px).
  double y_max = 0.0;

  /// True if the box has no area (x_max <= x_min or y_max <= y_min, or a NaN edge).
  bool IsEmpty() const { return !(x_max > x_min && y_max > y_min); }
  /// x_max - x_min (px), or 0 for an empty box.
  double Width() const { return IsEmpty() ? 0.0 : x_max - x_min; }
  /// y_max - y_min (px), or 0 for an empty box.
  double Height() const { return IsEmpty() ? 0.0 : y_max - y_min; }
  /// Width() * Height() (px^2).
  double Area() const { return Width() * Height(); }
  /// The centre ((x_min + x_max) / 2, (y_min + y_max) / 2) (px).
  Eigen::Vector2d Centre() const { return {0.5 * (x_min + x_max), 0.5 * (y_min + y_max)}; }
  /// The overlap of this box and `other` (empty if they do not overlap).
  Box2 Intersection(const Box2& other) const;
  /// Intersection over union in [0, 1]; 0 when the union has no area.
  double IoU(const Box2& other) const;
  /// This box clipped to the image [0, width_px] x [0, height_px]; a box wholly outside comes
  /// back empty. Throws std::invalid_argument unless both sizes are finite and positive.
  Box2 Clip(double width_px, double height_px) const;

  /// The tightest box around the columns (x, y) of `points_px` (px, shape [2, N]). Throws
  /// std::invalid_argument if N = 0 or an entry is not finite.
  static Box2 Bound(const Eigen::Matrix2Xd& points_px);
};

}  // namespace graspose::geometry
