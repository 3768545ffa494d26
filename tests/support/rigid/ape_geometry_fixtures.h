// Geometry fixtures shared by the APE crop-geometry and data tests: a 320 x 240 camera and a
// 60 x 40 x 50 mm box object, with its projected box computed without PinholeCamera.
#pragma once

#include <Eigen/Core>

#include "graspose/camera/pinhole_camera.h"
#include "graspose/geometry/box.h"
#include "graspose/geometry/rigid_transform.h"
#include "graspose/geometry/rotation.h"
#include "support/common/camera_fixtures.h"

namespace graspose::testing {

// Pure affine pixel maps of values below 10^3 px: a few ulps.
inline constexpr double kPixelMapTolerance_px = 1e-9;
// Rotations built from unit vectors and matrix products: a few ulps of 1.
inline constexpr double kRotationTolerance_rad = 1e-12;

// The camera of the synthetic dataset: small images keep blending and cropping fast.
inline camera::Intrinsics TestIntrinsics() { return SquarePixels(320, 240, 300.0, 161.5, 118.25); }

// The object: a 60 x 40 x 50 mm box around its centre (BOP models' origin).
inline geometry::Box3 ObjectBox() {
  return geometry::Box3::FromDimensions(0.06, 0.04, 0.05, geometry::BoxOrigin::kCentre);
}

inline geometry::RigidTransform ObjectPose(const Eigen::Vector3d& omega,
                                           const Eigen::Vector3d& p_CO) {
  return geometry::RigidTransform(geometry::ExpSO3(omega), p_CO);
}

// The object's box projected by a distortion-free `K`, bounded and clipped (computed here
// without PinholeCamera).
inline geometry::Box2 ExpectedProjectedBox(const camera::Intrinsics& K,
                                           const geometry::RigidTransform& X_CO) {
  const Eigen::Matrix<double, 3, 8> corners = ObjectBox().Corners();
  Eigen::Matrix2Xd pixels(2, 8);
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d p = X_CO * Eigen::Vector3d(corners.col(i));
    pixels.col(i) = Eigen::Vector2d(K.fx * p.x() / p.z() + K.cx, K.fy * p.y() / p.z() + K.cy);
  }
  return geometry::Box2::Bound(pixels).Clip(K.width_px, K.height_px);
}

}  // namespace graspose::testing
