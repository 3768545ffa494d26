// GoogleMock matchers for rotations, quaternions and rigid transforms (header-only; include it
// from tests that link graspose::geometry).
//
//   EXPECT_THAT(R, IsNearRotation(R_expected, 1e-12));        // geodesic angle (rad)
//   EXPECT_THAT(q_wxyz, IsNearQuaternionWxyz(q_expected, 1e-12));  // accepts q and -q
//   EXPECT_THAT(X, IsNearTransform(X_expected, 1e-12, 1e-9));  // rad, m
#pragma once

#include <gmock/gmock.h>

#include <Eigen/Core>
#include <algorithm>

#include "graspose/geometry/rigid_transform.h"
#include "graspose/geometry/rotation.h"

namespace graspose::testing {

/// Matches a rotation matrix (in SO(3) within kRotationTolerance, so reflections fail) whose
/// geodesic angle to `expected` is at most `tolerance_rad`.
MATCHER_P2(IsNearRotation, expected, tolerance_rad,
           "is a rotation within " + ::testing::PrintToString(tolerance_rad) +
               " rad of the expected one") {
  const Eigen::Matrix3d actual = arg;
  const Eigen::Matrix3d wanted = expected;
  const double deviation = geometry::RotationDeviation(actual);
  if (!(deviation <= geometry::kRotationTolerance)) {
    *result_listener << "which is not a rotation (deviation " << deviation << ")";
    return false;
  }
  const double angle = geometry::GeodesicAngle(actual, wanted);
  *result_listener << "whose geodesic angle to the expected rotation is " << angle << " rad";
  return angle <= tolerance_rad;
}

/// Matches a quaternion (w, x, y, z) equal to `expected` or to -`expected` (the same rotation)
/// within `tolerance` on every component.
MATCHER_P2(IsNearQuaternionWxyz, expected, tolerance,
           "is the quaternion (w, x, y, z) +-[" +
               ::testing::PrintToString(std::vector<double>{expected(0), expected(1), expected(2),
                                                            expected(3)}) +
               "] within " + ::testing::PrintToString(tolerance)) {
  const Eigen::Vector4d actual = arg;
  const Eigen::Vector4d wanted = expected;
  const double same = (actual - wanted).cwiseAbs().maxCoeff();
  const double opposite = (actual + wanted).cwiseAbs().maxCoeff();
  *result_listener << "whose max component error is " << std::min(same, opposite) << " (q: " << same
                   << ", -q: " << opposite << ")";
  return std::min(same, opposite) <= tolerance;
}

/// Matches a RigidTransform within `tolerance_rad` (geodesic angle) and `tolerance_m`
/// (Euclidean translation distance) of `expected`.
MATCHER_P3(IsNearTransform, expected, tolerance_rad, tolerance_m,
           "is a transform within " + ::testing::PrintToString(tolerance_rad) + " rad and " +
               ::testing::PrintToString(tolerance_m) + " m of " +
               ::testing::PrintToString(expected)) {
  const geometry::RigidTransform& actual = arg;
  const double angle = geometry::GeodesicAngle(actual.rotation(), expected.rotation());
  const double distance = (actual.translation() - expected.translation()).norm();
  *result_listener << "which is " << angle << " rad and " << distance << " m away";
  return angle <= tolerance_rad && distance <= tolerance_m;
}

}  // namespace graspose::testing
