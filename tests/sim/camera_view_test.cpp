#include "graspose/sim/camera_view.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>
#include <stdexcept>

#include "graspose/core/math.h"
#include "graspose/core/random.h"
#include "graspose/sim/world.h"
#include "support/common/camera_fixtures.h"

namespace graspose::sim {
namespace {

using ::testing::HasSubstr;
using testing::SquarePixels;

using core::kPi;
// Round trips and the flip are exact up to a few double roundings.
constexpr double kExactTolerance = 1e-12;

geometry::RigidTransform RandomPose(core::Rng& rng) {
  return geometry::RigidTransform::FromRvecTvec(
      Eigen::Vector3d(rng.Uniform(-3, 3), rng.Uniform(-3, 3), rng.Uniform(-3, 3)),
      Eigen::Vector3d(rng.Uniform(-2, 2), rng.Uniform(-2, 2), rng.Uniform(-2, 2)));
}

TEST(ToMujocoCameraFrame, FlipsYAndZAndKeepsX) {
  core::Rng rng(11);
  for (int sample = 0; sample < 50; ++sample) {
    const geometry::RigidTransform X_WC = RandomPose(rng);
    const geometry::RigidTransform X_WCm = ToMujocoCameraFrame(X_WC);
    const Eigen::Matrix3d& R_WC = X_WC.rotation();
    const Eigen::Matrix3d& R_WCm = X_WCm.rotation();
    // MuJoCo looks along its -z: the same world direction as OpenCV's +z (forward).
    EXPECT_TRUE((R_WCm * -Eigen::Vector3d::UnitZ()).isApprox(R_WC.col(2), kExactTolerance));
    // MuJoCo's +y (up in the image) is OpenCV's -y (y points down the image).
    EXPECT_TRUE(R_WCm.col(1).isApprox(-R_WC.col(1), kExactTolerance));
    EXPECT_TRUE(R_WCm.col(0).isApprox(R_WC.col(0), kExactTolerance));
    EXPECT_NEAR(R_WCm.determinant(), 1.0, kExactTolerance);
    EXPECT_TRUE(X_WCm.translation().isApprox(X_WC.translation(), kExactTolerance));
  }
}

TEST(ToMujocoCameraFrame, RoundTripsThroughFromMujocoCameraFrame) {
  core::Rng rng(12);
  for (int sample = 0; sample < 50; ++sample) {
    const geometry::RigidTransform X_WC = RandomPose(rng);
    EXPECT_TRUE(FromMujocoCameraFrame(ToMujocoCameraFrame(X_WC))
                    .IsNearlyEqualTo(X_WC, kExactTolerance, kExactTolerance));
    EXPECT_TRUE(ToMujocoCameraFrame(FromMujocoCameraFrame(X_WC))
                    .IsNearlyEqualTo(X_WC, kExactTolerance, kExactTolerance));
  }
  // Identity: OpenCV's camera at the origin looks along +z; MuJoCo's frame is a half turn
  // about x.
  const Eigen::Matrix3d R = ToMujocoCameraFrame(geometry::RigidTransform()).rotation();
  EXPECT_TRUE(R.isApprox(Eigen::Vector3d(1, -1, -1).asDiagonal().toDenseMatrix()));
}

TEST(FovY, ConvertsToFocalLengthAndBack) {
  // A 90 deg field of view over 480 rows: tan(45 deg) = 1, so fy = 240.
  EXPECT_NEAR(FocalLengthFromFovY(90.0, 480), 240.0, 1e-9);
  EXPECT_NEAR(FovYDegFromFocalLength(240.0, 480), 90.0, 1e-9);
  // fovy = 2 atan(H / (2 fy)), e.g. a Kinect-like fy = 525 at 480 rows gives 49.1 deg.
  EXPECT_NEAR(FovYDegFromFocalLength(525.0, 480), 2.0 * std::atan(240.0 / 525.0) * 180.0 / kPi,
              1e-12);
  for (double fov : {1e-3, 10.0, 45.0, 120.0, 179.9}) {
    for (int height : {1, 77, 480, 2000}) {
      EXPECT_NEAR(FovYDegFromFocalLength(FocalLengthFromFovY(fov, height), height), fov,
                  1e-9 * fov);
    }
  }
  EXPECT_THROW(FocalLengthFromFovY(0.0, 480), std::invalid_argument);
  EXPECT_THROW(FocalLengthFromFovY(180.0, 480), std::invalid_argument);
  EXPECT_THROW(FocalLengthFromFovY(45.0, 0), std::invalid_argument);
  EXPECT_THROW(FovYDegFromFocalLength(-1.0, 480), std::invalid_argument);
  EXPECT_THROW(FovYDegFromFocalLength(NAN, 480), std::invalid_argument);
}

TEST(IntrinsicsFromFovY, PutsThePrincipalPointAtTheImageCentre) {
  const camera::Intrinsics even = IntrinsicsFromFovY(60.0, 640, 480);
  EXPECT_DOUBLE_EQ(even.cx, 319.5);
  EXPECT_DOUBLE_EQ(even.cy, 239.5);
  EXPECT_DOUBLE_EQ(even.fx, even.fy);
  EXPECT_NEAR(even.fy, 240.0 / std::tan(30.0 * kPi / 180.0), 1e-9);
  const camera::Intrinsics odd = IntrinsicsFromFovY(60.0, 101, 77);
  EXPECT_DOUBLE_EQ(odd.cx, 50.0);
  EXPECT_DOUBLE_EQ(odd.cy, 38.0);
  EXPECT_TRUE(odd.distortion.IsZero());
  EXPECT_THROW(IntrinsicsFromFovY(60.0, 0, 77), std::invalid_argument);
}

TEST(LookAt, PointsTheOpticalAxisAtTheTargetWithUpUp) {
  core::Rng rng(13);
  for (int sample = 0; sample < 50; ++sample) {
    const Eigen::Vector3d eye(rng.Uniform(-2, 2), rng.Uniform(-2, 2), rng.Uniform(-2, 2));
    const Eigen::Vector3d target(rng.Uniform(-2, 2), rng.Uniform(-2, 2), rng.Uniform(-2, 2));
    const Eigen::Vector3d up(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1));
    const geometry::RigidTransform X_WC = LookAt(eye, target, up);
    const Eigen::Matrix3d& R = X_WC.rotation();
    EXPECT_TRUE(R.col(2).isApprox((target - eye).normalized(), 1e-12));
    EXPECT_TRUE(X_WC.translation().isApprox(eye));
    // The up vector projects onto the image's -y (towards row 0) and has no x component.
    EXPECT_LT(R.col(1).dot(up), 0.0);
    EXPECT_NEAR(R.col(0).dot(up), 0.0, 1e-12);
    // The target projects to the principal point: it lies on the optical axis.
    const Eigen::Vector3d p_CT = X_WC.inverse() * target;
    EXPECT_NEAR(p_CT.x(), 0.0, 1e-12);
    EXPECT_NEAR(p_CT.y(), 0.0, 1e-12);
    EXPECT_GT(p_CT.z(), 0.0);
  }
  // Looking along the world's +y with z up: image right is the world's +x.
  const geometry::RigidTransform X_WC =
      LookAt(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ());
  EXPECT_TRUE(X_WC.rotation().col(0).isApprox(Eigen::Vector3d::UnitX()));
  EXPECT_TRUE(X_WC.rotation().col(1).isApprox(-Eigen::Vector3d::UnitZ()));
}

TEST(LookAt, RejectsDegenerateDirections) {
  const Eigen::Vector3d p(1, 2, 3);
  EXPECT_THROW(LookAt(p, p), std::invalid_argument);
  EXPECT_THROW(LookAt(p, p + Eigen::Vector3d(0, 0, -1)), std::invalid_argument);
  EXPECT_THROW(LookAt(p, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()), std::invalid_argument);
  EXPECT_THROW(LookAt(p, Eigen::Vector3d(NAN, 0, 0)), std::invalid_argument);
}

TEST(CameraView, ValidateAcceptsSquarePixelsAndAnyPrincipalPoint) {
  const CameraView centred{camera::PinholeCamera(SquarePixels(640, 480, 500, 319.5, 239.5)),
                           geometry::RigidTransform()};
  EXPECT_NO_THROW(centred.ValidateOrThrow());
  const CameraView off_centre{camera::PinholeCamera(SquarePixels(640, 480, 500, 100, 400)),
                              geometry::RigidTransform()};
  EXPECT_NO_THROW(off_centre.ValidateOrThrow());
  camera::Intrinsics nearly = SquarePixels(640, 480, 500, 320, 240);
  nearly.fx = 500.0 * (1.0 + 0.5 * kFocalLengthRelativeTolerance);
  const CameraView nearly_square{camera::PinholeCamera(nearly), geometry::RigidTransform()};
  EXPECT_NO_THROW(nearly_square.ValidateOrThrow());
}

TEST(CameraView, ValidateRejectsWhatMujocoCannotRender) {
  camera::Intrinsics k = SquarePixels(640, 480, 500, 320, 240);
  k.fx = 501.0;
  try {
    CameraView{camera::PinholeCamera(k), geometry::RigidTransform()}.ValidateOrThrow();
    ADD_FAILURE() << "fx != fy accepted";
  } catch (const std::invalid_argument& error) {
    EXPECT_THAT(error.what(), HasSubstr("fx (501) and fy (500) must be equal"));
  }
  k = SquarePixels(640, 480, 500, 320, 240);
  k.distortion.k1 = 0.1;
  const CameraView distorted{camera::PinholeCamera(k), geometry::RigidTransform()};
  EXPECT_THROW(distorted.ValidateOrThrow(), std::invalid_argument);

  CameraView view{camera::PinholeCamera(SquarePixels(64, 48, 50, 32, 24)),
                  geometry::RigidTransform()};
  view.near_m = -0.1;
  EXPECT_THROW(view.ValidateOrThrow(), std::invalid_argument);
  view.near_m = 1.0;
  view.far_m = 0.5;
  EXPECT_THROW(view.ValidateOrThrow(), std::invalid_argument);
  view.far_m = INFINITY;
  EXPECT_THROW(view.ValidateOrThrow(), std::invalid_argument);
  view.far_m = 0.0;  // default far, resolved when rendering
  EXPECT_NO_THROW(view.ValidateOrThrow());
}

TEST(ModelCameraView, UsesTheMjcfCameraPoseAndFieldOfView) {
  const World world = World::FromXmlString(
      "<mujoco><worldbody><body name=\"wrist\" pos=\"0.2 0 1\" euler=\"0 0 90\">"
      "<camera name=\"eye\" pos=\"0 0 0.1\" xyaxes=\"1 0 0 0 0 1\" fovy=\"50\"/>"
      "</body></worldbody></mujoco>");
  const CameraView view = ModelCameraView(world, "eye", 160, 120);
  EXPECT_EQ(view.camera.width_px(), 160);
  EXPECT_EQ(view.camera.height_px(), 120);
  EXPECT_NEAR(view.camera.intrinsics().fy, FocalLengthFromFovY(50.0, 120), 1e-9);
  EXPECT_DOUBLE_EQ(view.camera.intrinsics().cx, 79.5);
  // xyaxes "1 0 0 0 0 1": MuJoCo's camera z = x cross y is the body's -y, so the camera looks
  // along the body's +y, which the body's 90 deg turn about z makes the world's -x; the
  // camera's up (MuJoCo +y) is the body's z, so OpenCV's y (down) is the world's -z.
  EXPECT_TRUE(view.X_WC.rotation().col(2).isApprox(Eigen::Vector3d(-1, 0, 0), 1e-9)) << view.X_WC;
  EXPECT_TRUE(view.X_WC.rotation().col(1).isApprox(Eigen::Vector3d(0, 0, -1), 1e-9));
  EXPECT_TRUE(view.X_WC.translation().isApprox(Eigen::Vector3d(0.2, 0, 1.1), 1e-12));
  EXPECT_THROW(ModelCameraView(world, "nose", 160, 120), std::invalid_argument);
}

}  // namespace
}  // namespace graspose::sim
