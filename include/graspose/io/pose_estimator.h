// The pose-estimator interface (ARCHITECTURE.md): an image and its camera in, object poses
// out. Pipelines that consume poses (next-best-view) take this interface, and apps/ wires in
// rigid's APE network or any other estimator, so no pipeline includes another.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "graspose/camera/pinhole_camera.h"
#include "graspose/geometry/box.h"
#include "graspose/geometry/rigid_transform.h"

namespace graspose::io {

/// One object found in an image.
struct PoseEstimate {
  /// BOP object id.
  int obj_id = 0;
  /// Pose of the object frame O in the camera frame C (m).
  geometry::RigidTransform X_CO;
  /// The object's 2D box (px, geometry/box.h convention).
  geometry::Box2 box;
  /// Confidence in [0, 1] (higher is better).
  double score = 0.0;
};

/// Estimates the poses of the objects it knows in a colour image.
class PoseEstimator {
 public:
  virtual ~PoseEstimator() = default;
  /// The poses found in `image_bgr` (CV_8UC3) taken by `camera` (the image's size must be the
  /// camera's), best first; empty when nothing is found. Throws std::invalid_argument for an
  /// image of another type or size.
  virtual std::vector<PoseEstimate> Estimate(const cv::Mat& image_bgr,
                                             const camera::PinholeCamera& camera) = 0;
};

}  // namespace graspose::io
