// Drawing pose estimates on images (`graspose predict` overlays): the object's 3D box, its
// axes, grasp points with approach arrows, the 2D detection box and a label.
#pragma once

#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "graspose/camera/pinhole_camera.h"
#include "graspose/geometry/box.h"
#include "graspose/geometry/rigid_transform.h"
#include "graspose/rigid/object/object.h"

namespace graspose::rigid {

/// What one overlay shows. Colours are BGR.
struct PoseOverlayItem {
  /// The object pose in the camera (m).
  geometry::RigidTransform X_CO;
  /// The object's box in its frame O (ObjectConfig::Box()).
  geometry::Box3 box_O;
  /// The 2D detection box (px); not drawn when empty.
  geometry::Box2 detection_box;
  /// Grasps in the camera frame (GraspPosesInFrame(object, X_CO)): point, approach arrow ending
  /// at the grasp point from the pre-grasp point, and the name.
  std::vector<GraspPose> grasps;
  /// Text drawn above the box ("drill 0.93"); "" for none.
  std::string label;
  /// Colour of the 3D box edges.
  cv::Scalar box_colour = cv::Scalar(0, 255, 255);
  /// Length of the drawn axes (m); 0: half the box diagonal.
  double axis_length_m = 0.0;
};

/// Draws `item` onto `image` (CV_8UC3, the camera's size; modified in place): the 12 edges of
/// the projected box (anti-aliased, 2 px), the x (red), y (green) and z (blue) axes from the
/// origin of O, the detection box (thin white), the grasps (magenta) and the label. Parts
/// behind the camera (z <= 1 cm in C) are skipped, lines are clipped to the image; nothing is
/// thrown for poses off the image. Throws std::invalid_argument if `image` is not CV_8UC3 of
/// the camera's size.
void DrawPoseOverlay(cv::Mat& image, const camera::PinholeCamera& camera,
                     const PoseOverlayItem& item);

}  // namespace graspose::rigid
