// Physical-edge labels (hem_labels.h): colour segmentation of a painted hem, edges near it,
// the exact border drawn with a depth test, and label agreement.
#include "graspose/cloth/labels/hem_labels.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

namespace graspose::cloth {
namespace {

TEST(SegmentHemColour, FindsTheHemUnderDimmerLightButNotTheFabric) {
  cv::Mat image(50, 50, CV_8UC3, cv::Scalar(190, 90, 64));       // blue fabric (BGR)
  image(cv::Rect(0, 0, 50, 6)).setTo(cv::Scalar(51, 217, 25));   // the green hem
  image(cv::Rect(0, 44, 50, 6)).setTo(cv::Scalar(25, 110, 13));  // the hem in shadow
  const cv::Mat hem = SegmentHemColour(image, {0.1, 0.85, 0.2}, HemColourConfig{});
  EXPECT_EQ(cv::countNonZero(hem(cv::Rect(0, 0, 50, 6))), 300);
  EXPECT_EQ(cv::countNonZero(hem(cv::Rect(0, 44, 50, 6))), 300);
  EXPECT_EQ(cv::countNonZero(hem(cv::Rect(0, 6, 50, 38))), 0);
  EXPECT_THROW(SegmentHemColour(image, {0.5, 0.5, 0.5}, HemColourConfig{}), std::invalid_argument);
}

TEST(LabelEdgesNear, KeepsTheEdgesWithinTheRadius) {
  cv::Mat edges = cv::Mat::zeros(20, 20, CV_8UC1);
  edges.row(5).setTo(255);
  edges.row(15).setTo(255);
  cv::Mat hem = cv::Mat::zeros(20, 20, CV_8UC1);
  hem.row(7).setTo(255);
  const cv::Mat labels = LabelEdgesNear(edges, hem, 2);
  EXPECT_EQ(cv::countNonZero(labels.row(5)), 20);
  EXPECT_EQ(cv::countNonZero(labels.row(15)), 0);
}

TEST(ExactHemMask, DrawsTheVisibleBorderOnly) {
  camera::Intrinsics K;
  K.width_px = 100;
  K.height_px = 100;
  K.fx = K.fy = 100;
  K.cx = K.cy = 49.5;
  const camera::PinholeCamera camera(K);
  // A 0.4 m square at z = 1 m in the camera (W = C); a wall at 0.9 m hides its right half.
  Eigen::Matrix3Xd border(3, 4);
  border << -0.2, 0.2, 0.2, -0.2, -0.2, -0.2, 0.2, 0.2, 1.0, 1.0, 1.0, 1.0;
  cv::Mat depth(100, 100, CV_32FC1, cv::Scalar(1.0f));
  ExactHemConfig config;
  config.thick_px = 1;
  const cv::Mat all = ExactHemMask(border, camera, geometry::RigidTransform(), depth, config);
  depth(cv::Rect(55, 0, 45, 100)).setTo(0.9f);
  const cv::Mat left = ExactHemMask(border, camera, geometry::RigidTransform(), depth, config);
  // The square spans pixels 29.5 to 69.5: 4 sides of ~40 px.
  EXPECT_NEAR(cv::countNonZero(all), 160, 8);
  EXPECT_EQ(cv::countNonZero(left(cv::Rect(56, 0, 44, 100))), 0);
  EXPECT_GT(cv::countNonZero(left(cv::Rect(0, 0, 54, 100))), 90);
}

TEST(CompareLabels, GivesTheIntersectionOverUnion) {
  cv::Mat a = cv::Mat::zeros(10, 10, CV_8UC1), b = cv::Mat::zeros(10, 10, CV_8UC1);
  a(cv::Rect(0, 0, 4, 1)).setTo(255);
  b(cv::Rect(2, 0, 4, 1)).setTo(255);
  const LabelAgreement agreement = CompareLabels(a, b);
  EXPECT_EQ(agreement.both, 2);
  EXPECT_DOUBLE_EQ(agreement.iou, 2.0 / 6.0);
  EXPECT_DOUBLE_EQ(CompareLabels(cv::Mat::zeros(3, 3, CV_8UC1), cv::Mat::zeros(3, 3, CV_8UC1)).iou,
                   1.0);
}

}  // namespace
}  // namespace graspose::cloth
