// The APE crop geometry (crop_geometry.h): crop windows and their pixel maps, crops at a depth,
// normalised depth, masks outside the box or disc, and the rotation frames.
#include "graspose/rigid/ape/crop_geometry.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "graspose/core/random.h"
#include "graspose/geometry/rotation.h"
#include "support/common/error_messages.h"
#include "support/common/geometry_matchers.h"
#include "support/rigid/ape_geometry_fixtures.h"

namespace graspose::rigid {
namespace {

using graspose::testing::ExpectedProjectedBox;
using graspose::testing::IsNearRotation;
using graspose::testing::kPixelMapTolerance_px;
using graspose::testing::kRotationTolerance_rad;
using graspose::testing::MessageOf;
using graspose::testing::ObjectBox;
using graspose::testing::ObjectPose;
using graspose::testing::TestIntrinsics;
using ::testing::HasSubstr;

// ViewingRayRotation's ray goes through Undistort, which iterates to 1e-12 in normalised
// coordinates (~1e-9 px at f = 300 px).
constexpr double kUndistortTolerance_px = 1e-6;
// Bilinear enlarging of a float image spreads an impulse into a tent that is symmetric about
// the mapped position up to float weights (~1e-7 relative).
constexpr double kCentroidTolerance_px = 1e-4;

// 50 seeded points in [-50, 150]^2 px (inside and outside the windows below).
std::vector<Eigen::Vector2d> SamplePoints(uint64_t seed) {
  core::Rng rng(seed);
  std::vector<Eigen::Vector2d> points;
  for (int i = 0; i < 50; ++i) points.emplace_back(rng.Uniform(-50, 150), rng.Uniform(-50, 150));
  return points;
}

// ---------------------------------------------------------------------------------------------
// Crop geometry

TEST(CropWindow, ImageToCropAndBackRoundTrip) {
  const std::vector<CropWindow> windows = {
      {Eigen::Vector2d(40.0, 30.0), 32.0},
      {Eigen::Vector2d(-3.25, 100.5), 7.5},
      {Eigen::Vector2d(120.7, 60.1), 211.3},
  };
  for (const CropWindow& window : windows) {
    for (const int size : {1, 32, 64, 255}) {
      for (const Eigen::Vector2d& point : SamplePoints(3)) {
        const Eigen::Vector2d crop = window.ImageToCrop(point, size);
        EXPECT_LT((window.CropToImage(crop, size) - point).norm(), kPixelMapTolerance_px);
        EXPECT_LT((window.ImageToCrop(window.CropToImage(point, size), size) - point).norm(),
                  kPixelMapTolerance_px);
      }
    }
  }
}

TEST(CropWindow, PixelsAreAreas) {
  // The window covering image pixels 10..41 x 20..51: its left edge is at 9.5 (pixel 10
  // covers [9.5, 10.5)), so its centre is (25.5, 35.5) and its side 32.
  const CropWindow window{Eigen::Vector2d(25.5, 35.5), 32.0};
  const Eigen::Vector2d half = Eigen::Vector2d::Constant(16.0);
  for (const int size : {32, 64, 16}) {
    // The window's left/top edge is the left/top edge of crop pixel 0: -0.5.
    EXPECT_LT(
        (window.ImageToCrop(window.centre_px - half, size) - Eigen::Vector2d(-0.5, -0.5)).norm(),
        kPixelMapTolerance_px);
    // The right/bottom edge is the far edge of the last crop pixel.
    EXPECT_LT(
        (window.ImageToCrop(window.centre_px + half, size) - Eigen::Vector2d::Constant(size - 0.5))
            .norm(),
        kPixelMapTolerance_px);
    // The centre is the crop's centre.
    EXPECT_LT(
        (window.ImageToCrop(window.centre_px, size) - Eigen::Vector2d::Constant(0.5 * size - 0.5))
            .norm(),
        kPixelMapTolerance_px);
  }
  // At scale 1 the image pixel of column 10 (whose left edge is 9.5 = 25.5 - 16) is crop pixel 0.
  EXPECT_LT((window.ImageToCrop(Eigen::Vector2d(10.0, 20.0), 32) - Eigen::Vector2d(0, 0)).norm(),
            kPixelMapTolerance_px);
  // At scale 2 an image pixel covers crop pixels 0 and 1; its centre is their shared edge.
  EXPECT_LT(
      (window.ImageToCrop(Eigen::Vector2d(10.0, 20.0), 64) - Eigen::Vector2d(0.5, 0.5)).norm(),
      kPixelMapTolerance_px);
}

TEST(CropAroundBox, CentresAWindowOfContextTimesTheLongerSide) {
  const geometry::Box2 box{10.0, 20.0, 50.0, 30.0};  // 40 x 10 px.
  const CropWindow window = CropAroundBox(box, 1.5);
  EXPECT_DOUBLE_EQ(window.side_px, 60.0);
  EXPECT_DOUBLE_EQ(window.centre_px.x(), 30.0);
  EXPECT_DOUBLE_EQ(window.centre_px.y(), 25.0);
  EXPECT_THAT(MessageOf<std::invalid_argument>([] {
                CropAroundBox(geometry::Box2{5.0, 5.0, 5.0, 9.0}, 1.3);
              }),
              HasSubstr("empty"));
  EXPECT_THAT(MessageOf<std::invalid_argument>([&box] { CropAroundBox(box, 0.0); }),
              HasSubstr("context (0)"));
}

TEST(RoundToPixels, MovesTheCentreByAtMostHalfAPixelAndGivesAWholeSide) {
  core::Rng rng(11);
  std::vector<CropWindow> windows = {{Eigen::Vector2d(0.0, 0.0), 0.3},
                                     {Eigen::Vector2d(10.5, -4.5), 9.5},
                                     {Eigen::Vector2d(10.25, 7.75), 10.0},
                                     {Eigen::Vector2d(-20.5, 33.5), 1.0}};
  for (int i = 0; i < 200; ++i) {
    windows.push_back(
        {Eigen::Vector2d(rng.Uniform(-100, 400), rng.Uniform(-100, 400)), rng.Uniform(0.2, 300.0)});
  }
  for (const CropWindow& window : windows) {
    const CropWindow rounded = RoundToPixels(window);
    SCOPED_TRACE(::testing::Message()
                 << "centre " << window.centre_px.transpose() << " side " << window.side_px);
    EXPECT_GE(rounded.side_px, 1.0);
    EXPECT_EQ(rounded.side_px, std::round(rounded.side_px));
    EXPECT_LE(std::abs(rounded.side_px - window.side_px), std::max(0.5, 1.0 - window.side_px));
    EXPECT_LE(std::abs(rounded.centre_px.x() - window.centre_px.x()), 0.5 + 1e-12);
    EXPECT_LE(std::abs(rounded.centre_px.y() - window.centre_px.y()), 0.5 + 1e-12);
    // The left and top edges lie on pixel boundaries (x = k - 0.5).
    const Eigen::Vector2d edge =
        rounded.centre_px - Eigen::Vector2d::Constant(0.5 * rounded.side_px + 0.5);
    EXPECT_EQ(edge.x(), std::round(edge.x()));
    EXPECT_EQ(edge.y(), std::round(edge.y()));
    // Rounding a rounded window changes nothing.
    const CropWindow again = RoundToPixels(rounded);
    EXPECT_EQ(again.side_px, rounded.side_px);
    EXPECT_EQ(again.centre_px, rounded.centre_px);
  }
}

// Where the brightest pixel of a single-channel view of `crop` is.
cv::Point Brightest(const cv::Mat& crop) {
  cv::Mat grey;
  cv::extractChannel(crop, grey, 0);
  cv::Point location;
  cv::minMaxLoc(grey, nullptr, nullptr, nullptr, &location);
  return location;
}

TEST(CropImage, PutsAMarkedPixelWhereImageToCropSays) {
  const CropWindow window = RoundToPixels({Eigen::Vector2d(40.3, 30.8), 32.4});
  ASSERT_EQ(window.side_px, 32.0);
  // Scale 1: one pixel.
  {
    cv::Mat image(80, 100, CV_8UC3, cv::Scalar::all(0));
    const Eigen::Vector2d marked(37.0, 22.0);
    image.at<cv::Vec3b>(22, 37) = cv::Vec3b(200, 100, 50);
    const cv::Mat crop = CropImage(image, window, 32);
    ASSERT_EQ(crop.size(), cv::Size(32, 32));
    ASSERT_EQ(crop.type(), CV_8UC3);
    const Eigen::Vector2d expected = window.ImageToCrop(marked, 32);
    EXPECT_EQ(Brightest(crop), cv::Point(static_cast<int>(std::lround(expected.x())),
                                         static_cast<int>(std::lround(expected.y()))));
    // Exactly on a pixel centre, and the only lit pixel, unchanged.
    EXPECT_NEAR(expected.x(), std::round(expected.x()), kPixelMapTolerance_px);
    EXPECT_NEAR(expected.y(), std::round(expected.y()), kPixelMapTolerance_px);
    EXPECT_EQ(cv::countNonZero(crop.reshape(1)), 3);
    EXPECT_EQ(crop.at<cv::Vec3b>(Brightest(crop)), cv::Vec3b(200, 100, 50));
  }
  // Scale 0.5 (a 64 px window into 32 px, area averaging): a 2 x 2 square aligned with the
  // averaging blocks lands whole on one crop pixel.
  {
    const CropWindow big = RoundToPixels({Eigen::Vector2d(40.3, 30.8), 64.0});
    const Eigen::Vector2d first = big.centre_px - Eigen::Vector2d::Constant(31.5);  // Column 0.
    const int x = static_cast<int>(std::lround(first.x())) + 10;
    const int y = static_cast<int>(std::lround(first.y())) + 6;
    cv::Mat image(80, 100, CV_8UC3, cv::Scalar::all(0));
    image(cv::Rect(x, y, 2, 2)).setTo(cv::Scalar(240, 120, 60));
    const cv::Mat crop = CropImage(image, big, 32);
    const Eigen::Vector2d expected = big.ImageToCrop(Eigen::Vector2d(x + 0.5, y + 0.5), 32);
    EXPECT_NEAR(expected.x(), 5.0, kPixelMapTolerance_px);
    EXPECT_NEAR(expected.y(), 3.0, kPixelMapTolerance_px);
    EXPECT_EQ(crop.at<cv::Vec3b>(3, 5), cv::Vec3b(240, 120, 60));
    EXPECT_EQ(cv::countNonZero(crop.reshape(1)), 3);
  }
  // Scale 2 (bilinear, float image): the impulse's tent is centred on the mapped point.
  {
    const CropWindow small = RoundToPixels({Eigen::Vector2d(40.3, 30.8), 16.0});
    cv::Mat image(80, 100, CV_32FC1, cv::Scalar::all(0));
    const Eigen::Vector2d marked(38.0, 27.0);
    image.at<float>(27, 38) = 1.0f;
    const cv::Mat crop = CropImage(image, small, 32);
    const cv::Moments m = cv::moments(crop);
    const Eigen::Vector2d expected = small.ImageToCrop(marked, 32);
    EXPECT_NEAR(m.m10 / m.m00, expected.x(), kCentroidTolerance_px);
    EXPECT_NEAR(m.m01 / m.m00, expected.y(), kCentroidTolerance_px);
  }
}

TEST(ResizeRegion, PadsWithBlackOutsideTheImage) {
  cv::Mat image(10, 20, CV_8UC1);
  for (int r = 0; r < image.rows; ++r) {
    for (int c = 0; c < image.cols; ++c)
      image.at<uint8_t>(r, c) = static_cast<uint8_t>(1 + r * 20 + c);
  }
  const cv::Rect region(-5, -3, 30, 16);
  const cv::Mat same = ResizeRegion(image, region, region.size(), false);
  ASSERT_EQ(same.size(), region.size());
  for (int r = 0; r < same.rows; ++r) {
    for (int c = 0; c < same.cols; ++c) {
      const int ir = r + region.y, ic = c + region.x;
      const bool inside = ir >= 0 && ir < image.rows && ic >= 0 && ic < image.cols;
      EXPECT_EQ(same.at<uint8_t>(r, c), inside ? image.at<uint8_t>(ir, ic) : 0)
          << "row " << r << " column " << c;
    }
  }
  // Entirely outside: black, of the image's type.
  const cv::Mat outside = ResizeRegion(cv::Mat(10, 20, CV_8UC3, cv::Scalar::all(255)),
                                       cv::Rect(25, 2, 8, 8), cv::Size(4, 4), false);
  EXPECT_EQ(outside.type(), CV_8UC3);
  EXPECT_EQ(cv::countNonZero(outside.reshape(1)), 0);
  // Nearest-neighbour halving keeps only pixel values that exist (a mask stays binary).
  cv::Mat mask(10, 20, CV_8UC1, cv::Scalar(0));
  mask(cv::Rect(3, 3, 5, 4)).setTo(255);
  const cv::Mat halved = ResizeRegion(mask, cv::Rect(-4, -2, 24, 12), cv::Size(12, 6), true);
  for (int r = 0; r < halved.rows; ++r) {
    for (int c = 0; c < halved.cols; ++c) {
      const uint8_t v = halved.at<uint8_t>(r, c);
      EXPECT_TRUE(v == 0 || v == 255) << int{v};
    }
  }
  EXPECT_GT(cv::countNonZero(halved), 0);
  EXPECT_THROW(ResizeRegion(cv::Mat(), cv::Rect(0, 0, 4, 4), cv::Size(2, 2), false),
               std::invalid_argument);
  EXPECT_THROW(ResizeRegion(image, cv::Rect(0, 0, 0, 4), cv::Size(2, 2), false),
               std::invalid_argument);
}

TEST(ImageToRegion, IsTheInverseOfRegionToImageAndMapsEdgesToEdges) {
  const cv::Rect region(13, -7, 50, 30);
  const cv::Size size(20, 24);
  for (const Eigen::Vector2d& point : SamplePoints(5)) {
    EXPECT_LT((RegionToImage(ImageToRegion(point, region, size), region, size) - point).norm(),
              kPixelMapTolerance_px);
    EXPECT_LT((ImageToRegion(RegionToImage(point, region, size), region, size) - point).norm(),
              kPixelMapTolerance_px);
  }
  // The region's top-left edge (pixel (13, -7)'s corner) and bottom-right edge.
  EXPECT_LT((ImageToRegion(Eigen::Vector2d(12.5, -7.5), region, size) - Eigen::Vector2d(-0.5, -0.5))
                .norm(),
            kPixelMapTolerance_px);
  EXPECT_LT((ImageToRegion(Eigen::Vector2d(62.5, 22.5), region, size) - Eigen::Vector2d(19.5, 23.5))
                .norm(),
            kPixelMapTolerance_px);
  // A square region maps like the CropWindow of the same pixels.
  const cv::Rect square(4, 9, 32, 32);
  const CropWindow window{Eigen::Vector2d(4 - 0.5 + 16, 9 - 0.5 + 16), 32.0};
  for (const Eigen::Vector2d& point : SamplePoints(6)) {
    EXPECT_LT(
        (ImageToRegion(point, square, cv::Size(64, 64)) - window.ImageToCrop(point, 64)).norm(),
        kPixelMapTolerance_px);
  }
}

// ---------------------------------------------------------------------------------------------
// Depth

TEST(NormalisedDepth, DepthFromNormalisedIsItsInverse) {
  camera::Intrinsics K = TestIntrinsics();
  K.fy = 330.0;  // f = sqrt(fx fy) must be used, not fx.
  const CropWindow window{Eigen::Vector2d(100.0, 80.0), 57.0};
  for (const double tz : {0.1, 0.5, 2.0}) {
    const double normalised = NormalisedDepth(tz, window, K, 0.09);
    EXPECT_NEAR(normalised, tz * 57.0 / std::sqrt(300.0 * 330.0) / 0.09, 1e-12);
    EXPECT_NEAR(DepthFromNormalised(normalised, window, K, 0.09), tz, 1e-12);
  }
}

TEST(DepthFromBox, RecoversTheDepthAtWhichTheTurnedBoxFillsTheBox) {
  const camera::PinholeCamera camera(TestIntrinsics());
  const geometry::Box3 box_O = ObjectBox();
  for (const Eigen::Vector3d& anchor_O :
       {Eigen::Vector3d::Zero().eval(), Eigen::Vector3d(0.01, -0.02, 0.03)}) {
    for (const double tz : {0.3, 0.6}) {
      const geometry::RigidTransform X_CO =
          ObjectPose(Eigen::Vector3d(0.4, -0.7, 0.2), Eigen::Vector3d(0.03, -0.02, tz));
      const Eigen::Vector3d anchor_C = X_CO * anchor_O;
      const geometry::Box2 seen = ProjectedBox(camera, box_O, X_CO);
      const geometry::Box2 expected = ExpectedProjectedBox(TestIntrinsics(), X_CO);
      EXPECT_NEAR(seen.x_min, expected.x_min, 1e-9);
      EXPECT_NEAR(seen.y_max, expected.y_max, 1e-9);
      const std::optional<double> depth =
          DepthFromBox(camera, X_CO.rotation(), box_O, anchor_O, *camera.Project(anchor_C), seen,
                       0.25 * anchor_C.z(), 4.0 * anchor_C.z());
      ASSERT_TRUE(depth.has_value());
      EXPECT_NEAR(*depth, anchor_C.z(), 1e-6 * anchor_C.z()) << "tz " << tz;
      // A box 10% wider and taller: 10% nearer (up to the perspective of the box's depth).
      const Eigen::Vector2d c = seen.Centre();
      const geometry::Box2 larger{c.x() - 0.55 * seen.Width(), c.y() - 0.55 * seen.Height(),
                                  c.x() + 0.55 * seen.Width(), c.y() + 0.55 * seen.Height()};
      const std::optional<double> nearer =
          DepthFromBox(camera, X_CO.rotation(), box_O, anchor_O, *camera.Project(anchor_C), larger,
                       0.25 * anchor_C.z(), 4.0 * anchor_C.z());
      ASSERT_TRUE(nearer.has_value());
      EXPECT_NEAR(*nearer / anchor_C.z(), 1.0 / 1.1, 0.03);
    }
  }
  const geometry::RigidTransform X_CO =
      ObjectPose(Eigen::Vector3d(0.4, -0.7, 0.2), Eigen::Vector3d(0.0, 0.0, 0.5));
  EXPECT_FALSE(DepthFromBox(camera, X_CO.rotation(), box_O, Eigen::Vector3d::Zero(),
                            Eigen::Vector2d(160.0, 120.0), geometry::Box2{}, 0.1, 2.0)
                   .has_value());
  EXPECT_THROW(DepthFromBox(camera, X_CO.rotation(), box_O, Eigen::Vector3d::Zero(),
                            Eigen::Vector2d(160.0, 120.0), geometry::Box2{0, 0, 10, 10}, 2.0, 1.0),
               std::invalid_argument);
}

TEST(NormalisedDepth, IsTheSameForACameraWithTwiceTheFocalLength) {
  const camera::Intrinsics K1 = TestIntrinsics();
  camera::Intrinsics K2 = K1;
  K2.width_px *= 2;
  K2.height_px *= 2;
  K2.fx *= 2;
  K2.fy *= 2;
  K2.cx = (K1.cx + 0.5) * 2 - 0.5;
  K2.cy = (K1.cy + 0.5) * 2 - 0.5;
  const double diameter = ObjectBox().Diameter();
  for (const Eigen::Vector3d& p_CO :
       {Eigen::Vector3d(0.0, 0.0, 0.4), Eigen::Vector3d(0.08, -0.05, 0.6),
        Eigen::Vector3d(-0.1, 0.07, 1.1)}) {
    const geometry::RigidTransform X_CO = ObjectPose(Eigen::Vector3d(0.4, -0.2, 0.9), p_CO);
    const CropWindow window1 = CropAroundBox(ExpectedProjectedBox(K1, X_CO), 1.3);
    const CropWindow window2 = CropAroundBox(ExpectedProjectedBox(K2, X_CO), 1.3);
    EXPECT_NEAR(window2.side_px, 2.0 * window1.side_px, 1e-9);
    const double n1 = NormalisedDepth(p_CO.z(), window1, K1, diameter);
    const double n2 = NormalisedDepth(p_CO.z(), window2, K2, diameter);
    EXPECT_NEAR(n2, n1, 1e-12 * n1);
    // And the depth recovered with the other camera's window is the true depth.
    EXPECT_NEAR(DepthFromNormalised(n1, window2, K2, diameter), p_CO.z(), 1e-12);
  }
}

// ---------------------------------------------------------------------------------------------
// Rotation frames

std::vector<Eigen::Vector2d> ImagePixels() {
  return {{0.0, 0.0},      {319.0, 0.0},  {0.0, 239.0}, {319.0, 239.0},
          {161.5, 118.25}, {200.0, 40.0}, {12.3, 150.7}};
}

TEST(CropAtDepth, SpansContextDiametersAtTheDepthAndItsNormalisedDepthIsTheContext) {
  const camera::Intrinsics K = TestIntrinsics();
  const double f = std::sqrt(K.fx * K.fy);
  const Eigen::Vector2d centre(101.25, 77.5);
  const CropWindow window = CropAtDepth(centre, 0.8, K, 0.2, 1.25);
  EXPECT_EQ(window.centre_px, centre);
  EXPECT_NEAR(window.side_px, 1.25 * 0.2 * f / 0.8, 1e-9);
  EXPECT_NEAR(NormalisedDepth(0.8, window, K, 0.2), 1.25, 1e-12);
  // Twice as far: half the side.
  EXPECT_NEAR(CropAtDepth(centre, 1.6, K, 0.2, 1.25).side_px, 0.5 * window.side_px, 1e-9);
  // A depth read far too small or large cannot ask for an enormous or empty crop.
  EXPECT_EQ(CropAtDepth(centre, 1e-6, K, 0.2, 1.0).side_px,
            4.0 * std::max(K.width_px, K.height_px));
  EXPECT_EQ(CropAtDepth(centre, 1e6, K, 0.2, 1.0).side_px, 4.0);
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { CropAtDepth(centre, 0.0, K, 0.2, 1.0); }),
              HasSubstr("depth (0 m)"));
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { CropAtDepth(centre, 0.5, K, -1.0, 1.0); }),
              HasSubstr("diameter_m (-1)"));
}

TEST(MaskOutsideDisc, ZeroesThePixelsWhoseCentresLieOutsideTheCentredDisc) {
  const cv::Mat crop(16, 16, CV_8UC3, cv::Scalar(10, 20, 30));
  const cv::Mat masked = MaskOutsideDisc(crop, 6.0);
  int kept = 0;
  for (int y = 0; y < 16; ++y) {
    for (int x = 0; x < 16; ++x) {
      const double d = std::hypot(x - 7.5, y - 7.5);
      const cv::Vec3b pixel = masked.at<cv::Vec3b>(y, x);
      EXPECT_EQ(pixel, d <= 6.0 ? cv::Vec3b(10, 20, 30) : cv::Vec3b(0, 0, 0))
          << "row " << y << " column " << x;
      kept += d <= 6.0;
    }
  }
  EXPECT_GT(kept, 100);  // About pi 6^2 = 113 pixels.
  EXPECT_LT(kept, 256);
}

TEST(ViewingRayRotation, MapsZOntoTheRayThroughThePixel) {
  camera::Intrinsics distorted = TestIntrinsics();
  distorted.distortion.k1 = -0.2;
  distorted.distortion.p1 = 0.001;
  for (const camera::Intrinsics& K : {TestIntrinsics(), distorted}) {
    const camera::PinholeCamera camera(K);
    for (const Eigen::Vector2d& pixel : ImagePixels()) {
      const Eigen::Matrix3d R_CV = ViewingRayRotation(camera, pixel);
      EXPECT_LT(geometry::RotationDeviation(R_CV), 1e-12);
      const Eigen::Vector3d z_V = R_CV.col(2);
      // The ray through the pixel, and the pixel it projects back to.
      const std::optional<Eigen::Vector2d> seen = camera.Project(z_V);
      ASSERT_TRUE(seen.has_value());
      EXPECT_LT((*seen - pixel).norm(), kUndistortTolerance_px) << pixel.transpose();
      EXPECT_NEAR(z_V.norm(), 1.0, 1e-12);
      // Smallest rotation: its axis is z x ray, which it leaves where it is.
      const Eigen::Vector3d axis = Eigen::Vector3d::UnitZ().cross(z_V);
      EXPECT_LT((R_CV * axis - axis).norm(), 1e-12);
      EXPECT_NEAR(geometry::GeodesicAngle(R_CV, Eigen::Matrix3d::Identity()),
                  std::acos(std::clamp(z_V.z(), -1.0, 1.0)), 1e-9);
    }
  }
  // At the principal point (distortion-free or not) the ray is the optical axis.
  const camera::PinholeCamera camera(distorted);
  EXPECT_THAT(ViewingRayRotation(camera, Eigen::Vector2d(161.5, 118.25)),
              IsNearRotation(Eigen::Matrix3d::Identity(), kRotationTolerance_rad));
}

TEST(RotationTarget, RotationFromTargetIsItsInverseInBothFrames) {
  const camera::PinholeCamera camera(TestIntrinsics());
  core::Rng rng(21);
  for (int i = 0; i < 20; ++i) {
    const Eigen::Matrix3d R_CO = geometry::ExpSO3(
        Eigen::Vector3d(rng.Uniform(-2, 2), rng.Uniform(-2, 2), rng.Uniform(-2, 2)));
    const Eigen::Vector2d centre(rng.Uniform(0, 320), rng.Uniform(0, 240));
    for (const RotationFrame frame : {RotationFrame::kCamera, RotationFrame::kViewingRay}) {
      const Eigen::Matrix3d target = RotationTarget(frame, R_CO, camera, centre);
      EXPECT_THAT(RotationFromTarget(frame, target, camera, centre),
                  IsNearRotation(R_CO, kRotationTolerance_rad));
    }
    EXPECT_EQ(RotationTarget(RotationFrame::kCamera, R_CO, camera, centre), R_CO);
    EXPECT_THAT(RotationTarget(RotationFrame::kViewingRay, R_CO, camera, centre),
                IsNearRotation(ViewingRayRotation(camera, centre).transpose() * R_CO,
                               kRotationTolerance_rad));
  }
}

TEST(RotationTarget, ViewingRayTargetIsUnchangedForAnObjectTurningWithItsRay) {
  const camera::PinholeCamera camera(TestIntrinsics());
  const Eigen::Matrix3d R_CO = geometry::ExpSO3(Eigen::Vector3d(0.7, -0.3, 1.1));
  const Eigen::Vector2d centre(161.5, 118.25);
  for (const Eigen::Vector2d& moved : ImagePixels()) {
    // The object moves to where `moved` sees it and turns with the ray: R_CO' = R_CV' R_CV^T
    // R_CO. It then looks in its crop as it did before.
    const Eigen::Matrix3d R_CO_moved =
        ViewingRayRotation(camera, moved) * ViewingRayRotation(camera, centre).transpose() * R_CO;
    EXPECT_THAT(RotationTarget(RotationFrame::kViewingRay, R_CO_moved, camera, moved),
                IsNearRotation(RotationTarget(RotationFrame::kViewingRay, R_CO, camera, centre),
                               kRotationTolerance_rad));
    // In the camera frame the target does change (except at the principal point).
    if ((moved - centre).norm() > 10.0) {
      EXPECT_GT(geometry::GeodesicAngle(
                    RotationTarget(RotationFrame::kCamera, R_CO_moved, camera, moved), R_CO),
                0.05);
    }
  }
}

TEST(CropBox, EncodesTheOffsetFromTheCentreAndTheSizeInCropSidesAndDecodesBack) {
  const geometry::Box2 box{8.0, 4.0, 40.0, 20.0};  // In a 64 px crop.
  const Eigen::Vector4d code = EncodeCropBox(box, 64);
  EXPECT_NEAR(code[0], (24.0 - 32.0) / 64.0, 1e-12);
  EXPECT_NEAR(code[1], (12.0 - 32.0) / 64.0, 1e-12);
  EXPECT_NEAR(code[2], 32.0 / 64.0, 1e-12);
  EXPECT_NEAR(code[3], 16.0 / 64.0, 1e-12);
  const geometry::Box2 back = DecodeCropBox(code, 64);
  EXPECT_NEAR(back.x_min, box.x_min, 1e-12);
  EXPECT_NEAR(back.y_min, box.y_min, 1e-12);
  EXPECT_NEAR(back.x_max, box.x_max, 1e-12);
  EXPECT_NEAR(back.y_max, box.y_max, 1e-12);
  // A negative size from an untrained network decodes to a small box, not an empty one.
  const geometry::Box2 tiny = DecodeCropBox(Eigen::Vector4d(0.0, 0.0, -0.3, 0.5), 64);
  EXPECT_NEAR(tiny.Width(), 1.0, 1e-12);
  EXPECT_NEAR(tiny.Height(), 32.0, 1e-12);
}

}  // namespace
}  // namespace graspose::rigid
