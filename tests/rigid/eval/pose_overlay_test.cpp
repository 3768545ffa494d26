#include "graspose/rigid/eval/pose_overlay.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>

#include "support/common/camera_fixtures.h"
#include "support/common/error_messages.h"

namespace graspose::rigid {
namespace {

using geometry::RigidTransform;
using ::testing::AllOf;
using ::testing::HasSubstr;

// 640 x 480 px, f = 600 px, principal point on a pixel centre: a point (x, y, z) in C lands on
// (320 + 600 x / z, 240 + 600 y / z), whole pixels for the poses below.
camera::PinholeCamera TestCamera() {
  return camera::PinholeCamera(testing::SquarePixels(640, 480, 600, 320, 240));
}

cv::Mat BlackImage() { return cv::Mat(480, 640, CV_8UC3, cv::Scalar(0, 0, 0)); }

// A 10 cm cube (x, y in [-5, 5] cm, z in [0, 10] cm) at 50 cm in front of the camera, facing
// it: the near face's corners project to (320 +- 60, 240 +- 60), the far face's to
// (320 +- 50, 240 +- 50).
PoseOverlayItem CubeItem() {
  PoseOverlayItem item;
  item.X_CO = RigidTransform(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 0.5));
  item.box_O = geometry::Box3::FromDimensions(0.1, 0.1, 0.1);
  return item;
}

cv::Vec3b At(const cv::Mat& image, int u, int v) { return image.at<cv::Vec3b>(v, u); }

bool Changed(const cv::Mat& image, int u, int v) { return At(image, u, v) != cv::Vec3b(0, 0, 0); }

int ChangedPixels(const cv::Mat& image, const cv::Rect& region) {
  cv::Mat grey;
  cv::cvtColor(image(region), grey, cv::COLOR_BGR2GRAY);
  return cv::countNonZero(grey);
}

int ChangedPixels(const cv::Mat& image) {
  return ChangedPixels(image, cv::Rect(0, 0, image.cols, image.rows));
}

// A colour channel counts as "on" above this and "off" below kOff: anti-aliased 2 px lines are
// at full intensity on their centre pixels, and blend into the black background only at the
// fringe.
constexpr int kOn = 200;
constexpr int kOff = 60;

TEST(DrawPoseOverlay, DrawsTheBoxCornersAndAxesAndLeavesFarPixelsAlone) {
  const camera::PinholeCamera camera = TestCamera();
  cv::Mat image = BlackImage();
  DrawPoseOverlay(image, camera, CubeItem());

  for (int u : {260, 380}) {
    for (int v : {180, 300}) EXPECT_TRUE(Changed(image, u, v)) << "near corner " << u << ", " << v;
  }
  for (int u : {270, 370}) {
    for (int v : {190, 290}) EXPECT_TRUE(Changed(image, u, v)) << "far corner " << u << ", " << v;
  }
  // The middle of the near face's top edge, in the box colour (BGR yellow).
  const cv::Vec3b edge = At(image, 320, 180);
  EXPECT_LT(edge[0], kOff);
  EXPECT_GT(edge[1], kOn);
  EXPECT_GT(edge[2], kOn);
  // The axes start at the origin of O (the middle of the near face) and are half the box
  // diagonal long (8.7 cm, 104 px at 50 cm): x to the right in red, y down in green.
  const cv::Vec3b x_axis = At(image, 350, 240);
  EXPECT_GT(x_axis[2], kOn);
  EXPECT_LT(x_axis[1], kOff);
  EXPECT_LT(x_axis[0], kOff);
  const cv::Vec3b y_axis = At(image, 320, 270);
  EXPECT_GT(y_axis[1], kOn);
  EXPECT_LT(y_axis[2], kOff);
  // Inside the far face, away from every line, and far from the box.
  EXPECT_FALSE(Changed(image, 290, 210));
  for (const auto& [u, v] : {std::pair{5, 5}, {634, 5}, {5, 474}, {634, 474}, {320, 60}}) {
    EXPECT_FALSE(Changed(image, u, v)) << u << ", " << v;
  }
  EXPECT_EQ(ChangedPixels(image, cv::Rect(0, 0, 640, 170)), 0);
  EXPECT_EQ(ChangedPixels(image, cv::Rect(0, 350, 640, 130)), 0);
  // The z axis points straight at the camera's centre: a dot at the origin, in blue.
  EXPECT_GT(At(image, 320, 240)[0], kOn);
}

TEST(DrawPoseOverlay, AxisLengthIsConfigurable) {
  const camera::PinholeCamera camera = TestCamera();
  PoseOverlayItem item = CubeItem();
  item.axis_length_m = 0.2;  // 240 px at 50 cm: the x axis reaches u = 560
  cv::Mat image = BlackImage();
  DrawPoseOverlay(image, camera, item);
  EXPECT_GT(At(image, 540, 240)[2], kOn);
  EXPECT_FALSE(Changed(image, 580, 240));
}

TEST(DrawPoseOverlay, DrawsTheDetectionBoxGraspsAndLabel) {
  const camera::PinholeCamera camera = TestCamera();
  PoseOverlayItem item = CubeItem();
  // Box2 covers pixels 100..149 in x and y.
  item.detection_box = geometry::Box2{100, 100, 150, 150};
  GraspPose grasp;
  grasp.name = "handle";
  grasp.p_CG = Eigen::Vector3d(0.1, 0.1, 0.5);  // pixel (440, 360)
  grasp.approach_C = Eigen::Vector3d::UnitZ();
  grasp.p_CPregrasp = Eigen::Vector3d(0.1, 0.1, 0.4);  // pixel (470, 390)
  item.grasps.push_back(grasp);

  // Above the box (rows up to 176, the box's top edge is at row 180).
  const cv::Rect above_box(250, 140, 160, 37);
  cv::Mat unlabelled = BlackImage();
  DrawPoseOverlay(unlabelled, camera, item);
  EXPECT_EQ(ChangedPixels(unlabelled, above_box), 0);

  item.label = "drill 0.93";
  cv::Mat image = BlackImage();
  DrawPoseOverlay(image, camera, item);
  EXPECT_GT(ChangedPixels(image, above_box), 20);

  const cv::Vec3b kWhite(255, 255, 255);
  for (const auto& [u, v] : {std::pair{100, 100}, {149, 100}, {100, 149}, {149, 149}, {125, 100}}) {
    EXPECT_EQ(At(image, u, v), kWhite) << u << ", " << v;
  }
  EXPECT_FALSE(Changed(image, 125, 125));
  EXPECT_FALSE(Changed(image, 99, 99));
  EXPECT_FALSE(Changed(image, 150, 150));

  const cv::Vec3b point = At(image, 440, 360);
  EXPECT_GT(point[0], kOn);
  EXPECT_LT(point[1], kOff);
  EXPECT_GT(point[2], kOn);
  // The approach arrow from the pre-grasp point.
  EXPECT_GT(At(image, 460, 380)[0], kOn);
  EXPECT_GT(At(image, 460, 380)[2], kOn);
  // The grasp's name, right of the point.
  EXPECT_GT(ChangedPixels(image, cv::Rect(447, 340, 60, 20)), 20);
}

TEST(DrawPoseOverlay, PosesBehindOrFarOffTheCameraDoNotThrow) {
  const camera::PinholeCamera camera = TestCamera();
  PoseOverlayItem item = CubeItem();
  item.label = "behind";
  GraspPose grasp;
  grasp.p_CG = Eigen::Vector3d(0, 0, -0.5);
  grasp.p_CPregrasp = Eigen::Vector3d(0, 0, -0.6);
  item.grasps.push_back(grasp);

  // Wholly behind the camera: nothing to draw, not even the label.
  item.X_CO = RigidTransform(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, -1));
  cv::Mat image = BlackImage();
  EXPECT_NO_THROW(DrawPoseOverlay(image, camera, item));
  EXPECT_EQ(ChangedPixels(image), 0);

  // Straddling the camera plane: only the part 1 cm or more in front is drawn. Of it only the
  // z axis (from z = 1 cm to 3.7 cm on the optical axis) projects onto the image: a blue dot.
  item.X_CO = RigidTransform(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, -0.05));
  image = BlackImage();
  EXPECT_NO_THROW(DrawPoseOverlay(image, camera, item));
  EXPECT_GT(At(image, 320, 240)[0], kOn);

  // Far off to the side, and absurdly far.
  for (double x : {100.0, 1e12, -1e300}) {
    item.X_CO = RigidTransform(Eigen::Matrix3d::Identity(), Eigen::Vector3d(x, 0, 1));
    image = BlackImage();
    EXPECT_NO_THROW(DrawPoseOverlay(image, camera, item)) << x;
    EXPECT_EQ(ChangedPixels(image), 0) << x;
  }

  // A grasp whose pre-grasp point is behind the camera: the visible part of the arrow.
  item = CubeItem();
  grasp.p_CG = Eigen::Vector3d(0.1, 0.1, 0.5);
  grasp.p_CPregrasp = Eigen::Vector3d(0.1, 0.1, -0.5);
  item.grasps = {grasp};
  image = BlackImage();
  EXPECT_NO_THROW(DrawPoseOverlay(image, camera, item));
  EXPECT_GT(At(image, 440, 360)[0], kOn);
}

TEST(DrawPoseOverlay, FollowsLensDistortion) {
  camera::Intrinsics intrinsics = testing::SquarePixels(640, 480, 600, 320, 240);
  intrinsics.distortion.k1 = -0.3;
  const camera::PinholeCamera camera(intrinsics);
  PoseOverlayItem item;
  item.X_CO = RigidTransform(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 0.5));
  item.box_O = geometry::Box3::FromDimensions(0.4, 0.3, 0.1);
  item.axis_length_m = 0.02;  // short axes, clear of the pixels checked below
  cv::Mat image = BlackImage();
  DrawPoseOverlay(image, camera, item);

  // Barrel distortion pulls the near corner (0.2, 0.15, 0.5) in from its pinhole pixel
  // (560, 420) to about (542, 406).
  const Eigen::Vector2d corner = *camera.Project(Eigen::Vector3d(0.2, 0.15, 0.5));
  EXPECT_TRUE(Changed(image, static_cast<int>(std::lround(corner.x())),
                      static_cast<int>(std::lround(corner.y()))));
  EXPECT_FALSE(Changed(image, 560, 420));
  // The near bottom edge bows outwards: its middle (0, 0.15, 0.5) lands at v = 415, 9 px below
  // the chord between its distorted ends.
  const Eigen::Vector2d middle = *camera.Project(Eigen::Vector3d(0, 0.15, 0.5));
  EXPECT_TRUE(Changed(image, 320, static_cast<int>(std::lround(middle.y()))));
  EXPECT_FALSE(Changed(image, 320, static_cast<int>(std::lround(corner.y()))));
}

TEST(DrawPoseOverlay, RejectsAnImageOfTheWrongTypeOrSize) {
  const camera::PinholeCamera camera = TestCamera();
  cv::Mat grey(480, 640, CV_8UC1, cv::Scalar(0));
  EXPECT_THAT(
      testing::MessageOf<std::invalid_argument>([&] { DrawPoseOverlay(grey, camera, CubeItem()); }),
      AllOf(HasSubstr("CV_8UC3"), HasSubstr("640 x 480")));
  cv::Mat small(240, 320, CV_8UC3, cv::Scalar(0, 0, 0));
  EXPECT_THAT(testing::MessageOf<std::invalid_argument>(
                  [&] { DrawPoseOverlay(small, camera, CubeItem()); }),
              HasSubstr("320 x 240"));
  cv::Mat floats(480, 640, CV_32FC3, cv::Scalar(0, 0, 0));
  EXPECT_THROW(DrawPoseOverlay(floats, camera, CubeItem()), std::invalid_argument);
  cv::Mat empty;
  EXPECT_THROW(DrawPoseOverlay(empty, camera, CubeItem()), std::invalid_argument);
  EXPECT_EQ(ChangedPixels(small), 0);
}

TEST(DrawPoseOverlay, RejectsAnInvalidBoxOrAxisLength) {
  const camera::PinholeCamera camera = TestCamera();
  cv::Mat image = BlackImage();
  PoseOverlayItem item = CubeItem();
  item.box_O.max_O.x() = -1.0;  // below min_O
  EXPECT_THROW(DrawPoseOverlay(image, camera, item), std::invalid_argument);
  item = CubeItem();
  item.axis_length_m = -0.1;
  EXPECT_THAT(
      testing::MessageOf<std::invalid_argument>([&] { DrawPoseOverlay(image, camera, item); }),
      HasSubstr("axis_length_m"));
}

}  // namespace
}  // namespace graspose::rigid
