#include "graspose/sim/renderer.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "graspose/core/random.h"
#include "graspose/sim/camera_view.h"
#include "graspose/sim/world.h"
#include "support/common/camera_fixtures.h"

namespace graspose::sim {
namespace {

using ::testing::HasSubstr;
using testing::SquarePixels;

// The brief's bar for depth: 1 mm. The 24-bit buffer resolves ~10 um at 1 m with MuJoCo's
// default near plane, and MuJoCo draws boxes as exact planes, so a real error would be a
// wrong formula or frame, far above this.
constexpr double kDepthTolerance_m = 1e-3;
// A projected silhouette corner or edge lies within 1 px of the rendered mask's boundary
// pixel centres (the brief's bar): a covered pixel centre lies inside the true outline, at
// most one pixel from it except at acute corners.
constexpr double kSilhouetteTolerance_px = 1.0;
// Pixel centres closer than this to the projected outline may go either way: OpenGL snaps
// vertices to 1/256 px (llvmpipe: 8 subpixel bits) and breaks ties by its fill rule.
constexpr double kRasterTieTolerance_px = 0.01;
// The centroid of a rendered sphere of radius ~8 px against the exact centre of its
// perspective ellipse: pixel quantisation of a disc that size and MuJoCo's 28-sided
// tessellation move it by < 0.1 px. Half a pixel (W/2 vs (W-1)/2 principal point) fails.
constexpr double kCentroidTolerance_px = 0.15;

const std::array<double, 3> kBoxHalfExtents_m = {0.10, 0.15, 0.05};

// A lone box (and a light) floating in empty space: everything else is background.
std::string BoxXml() {
  std::ostringstream xml;
  // A matte material: a specular highlight would whiten the colour checks.
  xml << R"(<mujoco>
  <asset><material name="matte" specular="0"/></asset>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1"/>
    <body name="box" mocap="true">
      <geom name="box_geom" type="box" material="matte" size=")"
      << kBoxHalfExtents_m[0] << " " << kBoxHalfExtents_m[1] << " " << kBoxHalfExtents_m[2]
      << R"(" rgba="0.8 0.3 0.2 1"/>
    </body>
  </worldbody>
</mujoco>)";
  return xml.str();
}

geometry::RigidTransform RandomBoxPose(core::Rng& rng) {
  return geometry::RigidTransform::FromRvecTvec(
      Eigen::Vector3d(rng.Uniform(-1.5, 1.5), rng.Uniform(-1.5, 1.5), rng.Uniform(-1.5, 1.5)),
      Eigen::Vector3d(rng.Uniform(-0.05, 0.05), rng.Uniform(-0.05, 0.05), rng.Uniform(0, 0.1)));
}

// The box's 8 corners in the world frame.
std::vector<Eigen::Vector3d> BoxCorners(const geometry::RigidTransform& X_WO) {
  std::vector<Eigen::Vector3d> corners;
  for (double sx : {-1.0, 1.0}) {
    for (double sy : {-1.0, 1.0}) {
      for (double sz : {-1.0, 1.0}) {
        corners.push_back(X_WO * Eigen::Vector3d(sx * kBoxHalfExtents_m[0],
                                                 sy * kBoxHalfExtents_m[1],
                                                 sz * kBoxHalfExtents_m[2]));
      }
    }
  }
  return corners;
}

CameraView ObliqueView(int width, int height) {
  // f scales with the width so every resolution sees the same field of view; the principal
  // point is off-centre on purpose.
  const double f = 0.8 * width;
  return CameraView{
      camera::PinholeCamera(SquarePixels(width, height, f, 0.47 * width, 0.53 * height)),
      LookAt(Eigen::Vector3d(0.45, -0.55, 0.75), Eigen::Vector3d(0.0, 0.0, 0.05))};
}

RenderOptions AllOutputs() {
  RenderOptions options;
  options.segmentation = true;
  return options;
}

TEST(Renderer, OutputsHaveTheRequestedSizeTypeAndOrientation) {
  World world = World::FromXmlString(BoxXml());
  Renderer renderer;
  for (const auto& [width, height] :
       std::vector<std::pair<int, int>>{{64, 48}, {101, 77}, {320, 240}, {33, 200}, {640, 480}}) {
    const RenderResult result = renderer.Render(world, ObliqueView(width, height), AllOutputs());
    EXPECT_EQ(result.rgb.type(), CV_8UC3);
    EXPECT_EQ(result.depth_m.type(), CV_32FC1);
    EXPECT_EQ(result.geom_id.type(), CV_32SC1);
    EXPECT_EQ(result.body_id.type(), CV_32SC1);
    EXPECT_EQ(result.skin_id.type(), CV_32SC1);
    for (const cv::Mat* image :
         {&result.rgb, &result.depth_m, &result.geom_id, &result.body_id, &result.skin_id}) {
      EXPECT_EQ(image->cols, width);
      EXPECT_EQ(image->rows, height);
    }
    EXPECT_GT(cv::countNonZero(result.body_id == world.BodyId("box")), 0) << width << "x" << height;
  }
}

TEST(Renderer, SkipsOutputsThatAreNotRequested) {
  World world = World::FromXmlString(BoxXml());
  Renderer renderer;
  RenderOptions options;
  options.rgb = false;
  options.depth = false;
  options.segmentation = true;
  RenderResult result = renderer.Render(world, ObliqueView(64, 48), options);
  EXPECT_TRUE(result.rgb.empty());
  EXPECT_TRUE(result.depth_m.empty());
  EXPECT_FALSE(result.geom_id.empty());
  options.segmentation = false;
  options.rgb = true;
  result = renderer.Render(world, ObliqueView(64, 48), options);
  EXPECT_FALSE(result.rgb.empty());
  EXPECT_TRUE(result.depth_m.empty());
  EXPECT_TRUE(result.geom_id.empty());
  options.rgb = false;
  EXPECT_THROW(renderer.Render(world, ObliqueView(64, 48), options), std::invalid_argument);
}

TEST(Renderer, BoxFaceDepthMatchesTheAnalyticPlane) {
  World world = World::FromXmlString(BoxXml());
  Renderer renderer;
  core::Rng rng(21);
  int checked = 0;
  double worst_m = 0.0;
  for (int sample = 0; sample < 6; ++sample) {
    const geometry::RigidTransform X_WO = RandomBoxPose(rng);
    world.SetBodyPose("box", X_WO);
    const CameraView view = ObliqueView(sample < 5 ? 320 : 640, sample < 5 ? 240 : 480);
    const RenderResult result = renderer.Render(world, view, AllOutputs());
    const geometry::RigidTransform X_CW = view.X_WC.inverse();
    const Eigen::Vector3d p_WEye = view.X_WC.translation();
    // The face most squarely turned to the camera.
    double best_cosine = -1.0;
    Eigen::Vector3d n_W = Eigen::Vector3d::Zero(), c_W = Eigen::Vector3d::Zero();
    for (int axis = 0; axis < 3; ++axis) {
      for (double sign : {-1.0, 1.0}) {
        const Eigen::Vector3d normal = sign * X_WO.rotation().col(axis);
        const Eigen::Vector3d centre = X_WO.translation() + kBoxHalfExtents_m[axis] * normal;
        const double cosine = normal.dot((p_WEye - centre).normalized());
        if (cosine > best_cosine) {
          best_cosine = cosine;
          n_W = normal;
          c_W = centre;
        }
      }
    }
    ASSERT_GT(best_cosine, 0.3);
    const Eigen::Vector3d n_C = X_CW.rotation() * n_W;
    const Eigen::Vector3d c_C = X_CW * c_W;
    const auto pixel = view.camera.Project(c_C);
    ASSERT_TRUE(pixel.has_value());
    // The face centre's pixel and its 8 neighbours, each against the plane depth along that
    // pixel centre's own ray.
    for (int dv = -1; dv <= 1; ++dv) {
      for (int du = -1; du <= 1; ++du) {
        const int col = static_cast<int>(std::lround(pixel->x())) + du;
        const int row = static_cast<int>(std::lround(pixel->y())) + dv;
        const Eigen::Vector3d ray = view.camera.Unproject(Eigen::Vector2d(col, row));
        const double expected_z = n_C.dot(c_C) / n_C.dot(ray);
        const double rendered_z = result.depth_m.at<float>(row, col);
        EXPECT_NEAR(rendered_z, expected_z, kDepthTolerance_m)
            << "sample " << sample << " pixel (" << col << ", " << row << ")";
        EXPECT_EQ(result.body_id.at<int>(row, col), world.BodyId("box"));
        worst_m = std::max(worst_m, std::abs(rendered_z - expected_z));
        ++checked;
      }
    }
  }
  EXPECT_EQ(checked, 54);
  RecordProperty("worst_depth_error_m", std::to_string(worst_m));
}

// Pixels of `mask` with a 4-neighbour outside it (or on the image border).
std::vector<cv::Point> BoundaryPixels(const cv::Mat& mask) {
  std::vector<cv::Point> boundary;
  for (int row = 0; row < mask.rows; ++row) {
    for (int col = 0; col < mask.cols; ++col) {
      if (!mask.at<uchar>(row, col)) continue;
      const bool edge = row == 0 || col == 0 || row == mask.rows - 1 || col == mask.cols - 1 ||
                        !mask.at<uchar>(row - 1, col) || !mask.at<uchar>(row + 1, col) ||
                        !mask.at<uchar>(row, col - 1) || !mask.at<uchar>(row, col + 1);
      if (edge) boundary.push_back({col, row});
    }
  }
  return boundary;
}

TEST(Renderer, BoxSilhouetteIsTheRasterisedOutlineOfItsProjectedCorners) {
  World world = World::FromXmlString(BoxXml());
  Renderer renderer;
  core::Rng rng(22);
  for (int sample = 0; sample < 4; ++sample) {
    const geometry::RigidTransform X_WO = RandomBoxPose(rng);
    world.SetBodyPose("box", X_WO);
    const CameraView view = ObliqueView(640, 480);
    RenderOptions options;
    options.rgb = false;
    options.depth = false;
    options.segmentation = true;
    const RenderResult result = renderer.Render(world, view, options);
    const cv::Mat mask = result.body_id == world.BodyId("box");

    // The silhouette of a convex box is the convex hull of its 8 projected corners
    // (camera::PinholeCamera::Project).
    std::vector<cv::Point2f> projected;
    for (const Eigen::Vector3d& p_WQ : BoxCorners(X_WO)) {
      const auto pixel = view.camera.Project(view.X_WC.inverse() * p_WQ);
      ASSERT_TRUE(pixel.has_value());
      ASSERT_TRUE(view.camera.Contains(*pixel)) << "corner out of view";
      projected.emplace_back(static_cast<float>(pixel->x()), static_cast<float>(pixel->y()));
    }
    std::vector<cv::Point2f> hull;
    cv::convexHull(projected, hull);
    ASSERT_GE(hull.size(), 4u);

    // OpenGL covers a pixel when its centre lies inside the outline, so the rendered mask must
    // be exactly the pixel centres inside the hull, up to ties on the outline itself.
    int ideal_pixels = 0, mismatched_far_from_outline = 0;
    for (int row = 0; row < mask.rows; ++row) {
      for (int col = 0; col < mask.cols; ++col) {
        const double inside_by_px = cv::pointPolygonTest(hull, cv::Point2f(col, row), true);
        const bool ideal = inside_by_px > 0.0;
        ideal_pixels += ideal ? 1 : 0;
        if (ideal != (mask.at<uchar>(row, col) != 0) &&
            std::abs(inside_by_px) > kRasterTieTolerance_px) {
          ++mismatched_far_from_outline;
          ADD_FAILURE() << "sample " << sample << " pixel (" << col << ", " << row << ") is "
                        << inside_by_px << " px inside the projected outline but "
                        << (ideal ? "not rendered" : "rendered");
        }
      }
    }
    EXPECT_EQ(mismatched_far_from_outline, 0);
    EXPECT_GT(ideal_pixels, 1000);

    // Each silhouette corner has a boundary pixel of the mask within 1 px, unless the corner
    // is so acute that no pixel centre of the ideal raster comes that close either (up to
    // 1.2 px in these samples); then the nearest rendered and ideal pixels coincide.
    const std::vector<cv::Point> boundary = BoundaryPixels(mask);
    ASSERT_FALSE(boundary.empty());
    for (const cv::Point2f& corner : hull) {
      double nearest = std::numeric_limits<double>::infinity();
      for (const cv::Point& pixel : boundary) {
        nearest =
            std::min(nearest, std::hypot(double{pixel.x - corner.x}, double{pixel.y - corner.y}));
      }
      double nearest_ideal = std::numeric_limits<double>::infinity();
      for (int row = static_cast<int>(corner.y) - 3; row <= static_cast<int>(corner.y) + 3; ++row) {
        for (int col = static_cast<int>(corner.x) - 3; col <= static_cast<int>(corner.x) + 3;
             ++col) {
          if (cv::pointPolygonTest(hull, cv::Point2f(col, row), true) > kRasterTieTolerance_px) {
            nearest_ideal =
                std::min(nearest_ideal, std::hypot(col - double{corner.x}, row - double{corner.y}));
          }
        }
      }
      EXPECT_LE(nearest, std::max(kSilhouetteTolerance_px, nearest_ideal))
          << "sample " << sample << " corner (" << corner.x << ", " << corner.y << ")";
    }
    // And every boundary pixel lies on the hull's outline.
    for (const cv::Point& pixel : boundary) {
      const double inside_by_px =
          cv::pointPolygonTest(hull, cv::Point2f(pixel.x, pixel.y), /*measureDist=*/true);
      EXPECT_GE(inside_by_px, -kRasterTieTolerance_px);
      EXPECT_LE(inside_by_px, kSilhouetteTolerance_px)
          << "sample " << sample << " boundary pixel (" << pixel.x << ", " << pixel.y << ")";
    }
  }
}

TEST(Renderer, SegmentationNamesTheBoxAndLeavesTheBackgroundEmpty) {
  World world = World::FromXmlString(BoxXml());
  world.SetBodyPose("box", geometry::RigidTransform());
  Renderer renderer;
  const CameraView view = ObliqueView(160, 120);
  const RenderResult result = renderer.Render(world, view, AllOutputs());
  const auto centre = view.camera.Project(view.X_WC.inverse() * Eigen::Vector3d::Zero());
  ASSERT_TRUE(centre.has_value());
  const int col = static_cast<int>(std::lround(centre->x()));
  const int row = static_cast<int>(std::lround(centre->y()));
  EXPECT_EQ(result.body_id.at<int>(row, col), world.BodyId("box"));
  EXPECT_EQ(result.geom_id.at<int>(row, col), world.GeomId("box_geom"));
  EXPECT_EQ(result.skin_id.at<int>(row, col), -1);
  EXPECT_GT(result.depth_m.at<float>(row, col), 0.0f);
  // The image corners see nothing.
  for (const cv::Point& corner :
       {cv::Point(0, 0), cv::Point(159, 0), cv::Point(0, 119), cv::Point(159, 119)}) {
    EXPECT_EQ(result.body_id.at<int>(corner), -1);
    EXPECT_EQ(result.geom_id.at<int>(corner), -1);
    EXPECT_EQ(result.depth_m.at<float>(corner), 0.0f);
  }
  // Only two labels exist, and depth is set exactly where the box is.
  const cv::Mat box = result.geom_id == world.GeomId("box_geom");
  const cv::Mat background = result.geom_id == -1;
  EXPECT_EQ(cv::countNonZero(box) + cv::countNonZero(background), 160 * 120);
  EXPECT_EQ(cv::countNonZero(box != (result.depth_m > 0.0f)), 0);
}

TEST(Renderer, SegmentationIdsAreValidWithMultisampling) {
  // Many touching geoms of several bodies: a blended edge colour would decode to a wrong or
  // out-of-range id.
  std::string xml = "<mujoco><worldbody><light pos=\"0 0 3\"/>";
  for (int i = 0; i < 12; ++i) {
    xml += "<body name=\"b" + std::to_string(i) + "\" pos=\"" + std::to_string(0.05 * (i % 4)) +
           " " + std::to_string(0.05 * (i / 4)) + " 0\"><geom type=\"sphere\" size=\"0.04\"/>" +
           "<geom type=\"box\" size=\"0.01 0.01 0.06\"/></body>";
  }
  xml += "</worldbody></mujoco>";
  World world = World::FromXmlString(xml);
  for (int multisamples : {0, 4}) {
    RendererConfig config;
    config.multisamples = multisamples;
    Renderer renderer(config);
    const CameraView view{camera::PinholeCamera(SquarePixels(200, 150, 180, 99.5, 74.5)),
                          LookAt(Eigen::Vector3d(0.3, -0.4, 0.5), Eigen::Vector3d(0.075, 0.05, 0))};
    const RenderResult result = renderer.Render(world, view, AllOutputs());
    std::set<int> seen;
    for (int row = 0; row < result.geom_id.rows; ++row) {
      for (int col = 0; col < result.geom_id.cols; ++col) {
        const int geom = result.geom_id.at<int>(row, col);
        const int body = result.body_id.at<int>(row, col);
        if (geom == -1) {
          EXPECT_EQ(body, -1);
          continue;
        }
        ASSERT_GE(geom, 0);
        ASSERT_LT(geom, world.geom_count());
        EXPECT_EQ(body, world.GeomBodyId(geom));
        seen.insert(geom);
      }
    }
    EXPECT_GE(seen.size(), 12u) << "multisamples " << multisamples;
  }
}

// The centre of the ellipse that a sphere of radius r at p_CS projects to (square pixels): the
// silhouette cone of half angle asin(r / |p_CS|) around the direction at angle theta from the
// optical axis meets the image plane in an ellipse whose major axis runs radially from
// tan(theta - alpha) to tan(theta + alpha), so its centre (= area centroid) is their mean.
Eigen::Vector2d SphereImageCentre(const camera::PinholeCamera& pinhole, const Eigen::Vector3d& p_CS,
                                  double radius_m) {
  const camera::Intrinsics& k = pinhole.intrinsics();
  const Eigen::Vector2d radial(p_CS.x(), p_CS.y());
  const Eigen::Vector2d principal(k.cx, k.cy);
  if (radial.norm() < 1e-12) return principal;
  const double theta = std::atan2(radial.norm(), p_CS.z());
  const double alpha = std::asin(radius_m / p_CS.norm());
  const double centre = 0.5 * (std::tan(theta + alpha) + std::tan(theta - alpha));
  return principal + k.fx * centre * radial.normalized();
}

// A sphere of `radius_m` at p_WS, to be moved.
std::string DotXml(double radius_m) {
  return "<mujoco><worldbody><light pos=\"0 0 3\"/><body name=\"dot\" mocap=\"true\">"
         "<geom name=\"dot_geom\" type=\"sphere\" size=\"" +
         std::to_string(radius_m) + "\"/></body></worldbody></mujoco>";
}

TEST(Renderer, ASphereAppearsAtItsProjectedPixel) {
  struct Case {
    int width, height;
    double f, cx, cy;
  };
  // Centred, off-centre, odd sizes; cx and cy in the pixel-centre convention.
  const std::vector<Case> cases = {{64, 48, 60, 31.5, 23.5},      {64, 48, 60, 20.0, 30.0},
                                   {101, 77, 90, 50.0, 38.0},     {101, 77, 95, 60.3, 30.8},
                                   {320, 240, 300, 159.5, 119.5}, {640, 480, 550, 300.0, 260.0}};
  core::Rng rng(23);
  Renderer renderer;
  const geometry::RigidTransform X_WC =
      LookAt(Eigen::Vector3d(0.2, -0.3, 1.0), Eigen::Vector3d(0.0, 0.1, 0.0));
  double worst_px = 0.0;
  for (const Case& c : cases) {
    const camera::PinholeCamera pinhole(SquarePixels(c.width, c.height, c.f, c.cx, c.cy));
    // About 8 px of image radius at 0.7 m.
    const double radius_m = 8.0 * 0.7 / c.f;
    World world = World::FromXmlString(DotXml(radius_m));
    for (int sample = 0; sample < 4; ++sample) {
      // A point within the central 60 % of the image, 0.5 to 0.9 m away.
      const double z = rng.Uniform(0.5, 0.9);
      const Eigen::Vector2d target(rng.Uniform(0.2, 0.8) * c.width,
                                   rng.Uniform(0.2, 0.8) * c.height);
      const Eigen::Vector3d p_CS = pinhole.BackProject(target, z);
      world.SetBodyPose(
          "dot", geometry::RigidTransform::FromRvecTvec(Eigen::Vector3d::Zero(), X_WC * p_CS));
      RenderOptions options;
      options.rgb = false;
      options.depth = false;
      options.segmentation = true;
      // The model's extent is the tiny sphere's, and so is MuJoCo's default far clip.
      CameraView view{pinhole, X_WC};
      view.far_m = 10.0;
      const RenderResult result = renderer.Render(world, view, options);
      const cv::Moments moments = cv::moments(result.body_id == world.BodyId("dot"), true);
      ASSERT_GT(moments.m00, 10.0);
      const Eigen::Vector2d centroid(moments.m10 / moments.m00, moments.m01 / moments.m00);
      const Eigen::Vector2d expected = SphereImageCentre(pinhole, p_CS, radius_m);
      EXPECT_LE((centroid - expected).norm(), kCentroidTolerance_px)
          << c.width << "x" << c.height << " cx " << c.cx << " cy " << c.cy << ": centroid "
          << centroid.transpose() << " expected " << expected.transpose();
      worst_px = std::max(worst_px, (centroid - expected).norm());
    }
  }
  RecordProperty("worst_centroid_error_px", std::to_string(worst_px));
}

TEST(Renderer, TexturedPlaneShowsTheImageUpright) {
  // 40 x 60 px: red top-left, green top-right, blue bottom-left, white bottom-right (BGR).
  cv::Mat image(40, 60, CV_8UC3);
  image(cv::Rect(0, 0, 30, 20)).setTo(cv::Scalar(0, 0, 255));
  image(cv::Rect(30, 0, 30, 20)).setTo(cv::Scalar(0, 255, 0));
  image(cv::Rect(0, 20, 30, 20)).setTo(cv::Scalar(255, 0, 0));
  image(cv::Rect(30, 20, 30, 20)).setTo(cv::Scalar(255, 255, 255));
  WorldOptions options;
  options.images["quadrants.png"] = image;
  // A 0.6 x 0.4 m plane (the image's aspect ratio) seen from 1 m above with +y up.
  World world = World::FromXmlString(R"(
    <mujoco>
      <asset>
        <texture name="quadrants" type="2d" file="quadrants.png"/>
        <material name="quadrants" texture="quadrants" texrepeat="1 1" specular="0"/>
      </asset>
      <worldbody>
        <light pos="0 0 2" dir="0 0 -1"/>
        <geom name="board" type="plane" size="0.3 0.2 0.01" material="quadrants"/>
      </worldbody>
    </mujoco>)",
                                     options);
  const CameraView view{
      camera::PinholeCamera(SquarePixels(120, 90, 100, 59.5, 44.5)),
      LookAt(Eigen::Vector3d(0, 0, 1), Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY())};
  Renderer renderer;
  const RenderResult result = renderer.Render(world, view, AllOutputs());
  // Quadrant centres on the plane, with the colour expected there (B, G, R).
  struct Probe {
    Eigen::Vector3d p_W;
    cv::Vec3b colour;
    const char* name;
  };
  const std::vector<Probe> probes = {{{-0.15, 0.1, 0}, {0, 0, 255}, "red (image top-left)"},
                                     {{0.15, 0.1, 0}, {0, 255, 0}, "green (image top-right)"},
                                     {{-0.15, -0.1, 0}, {255, 0, 0}, "blue (image bottom-left)"},
                                     {{0.15, -0.1, 0}, {255, 255, 255}, "white (bottom-right)"}};
  for (const Probe& probe : probes) {
    const Eigen::Vector2d pixel = *view.camera.Project(view.X_WC.inverse() * probe.p_W);
    const cv::Vec3b rendered =
        result.rgb.at<cv::Vec3b>(static_cast<int>(pixel.y()), static_cast<int>(pixel.x()));
    // Lighting scales the colour, so compare which channels are lit: a channel the texture
    // has at 255 must be bright, one at 0 dark.
    for (int channel = 0; channel < 3; ++channel) {
      if (probe.colour[channel] == 255) {
        EXPECT_GT(rendered[channel], 100) << probe.name << " channel " << channel;
      } else {
        EXPECT_LT(rendered[channel], 40) << probe.name << " channel " << channel;
      }
    }
  }
  // The upright board also sits where it should: the projected plane outline is its silhouette.
  EXPECT_EQ(result.geom_id.at<int>(45, 60), world.GeomId("board"));
  EXPECT_EQ(result.geom_id.at<int>(45, 5), -1);  // 0.6 m plane spans columns 29.5..89.5
}

TEST(Renderer, ClipDistancesBoundWhatIsDrawn) {
  World world = World::FromXmlString(BoxXml());
  world.SetBodyPose("box", geometry::RigidTransform());
  Renderer renderer;
  CameraView view{
      camera::PinholeCamera(SquarePixels(80, 60, 70, 39.5, 29.5)),
      LookAt(Eigen::Vector3d(0, 0, 1.0), Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY())};
  // The top face is 0.95 m away.
  RenderResult result = renderer.Render(world, view, AllOutputs());
  EXPECT_NEAR(result.depth_m.at<float>(30, 40), 0.95, kDepthTolerance_m);
  EXPECT_DOUBLE_EQ(result.near_m, world.default_near_m());
  EXPECT_DOUBLE_EQ(result.far_m, world.default_far_m());
  view.far_m = 0.9;
  result = renderer.Render(world, view, AllOutputs());
  EXPECT_EQ(cv::countNonZero(result.depth_m), 0);
  EXPECT_EQ(cv::countNonZero(result.geom_id != -1), 0);
  EXPECT_DOUBLE_EQ(result.far_m, 0.9);
  view.far_m = 0.0;
  view.near_m = 1.2;  // beyond the whole box
  result = renderer.Render(world, view, AllOutputs());
  EXPECT_EQ(cv::countNonZero(result.depth_m), 0);
  view.near_m = world.default_far_m() + 1.0;  // near beyond the default far
  try {
    renderer.Render(world, view, AllOutputs());
    ADD_FAILURE() << "far <= near accepted";
  } catch (const std::invalid_argument& error) {
    EXPECT_THAT(error.what(), HasSubstr("must lie beyond the near clip"));
  }
}

TEST(Renderer, SkyboxShowsInColourButNotInDepth) {
  World world = World::FromXmlString(R"(
    <mujoco>
      <asset>
        <texture type="skybox" builtin="flat" rgb1="0.2 0.6 0.9" width="32" height="32"/>
      </asset>
      <worldbody>
        <light pos="0 0 3"/>
        <geom name="ball" type="sphere" size="0.1"/>
      </worldbody>
    </mujoco>)");
  Renderer renderer;
  const CameraView view{camera::PinholeCamera(SquarePixels(64, 48, 50, 31.5, 23.5)),
                        LookAt(Eigen::Vector3d(0, -1, 0.2), Eigen::Vector3d::Zero())};
  const RenderResult result = renderer.Render(world, view, AllOutputs());
  const cv::Vec3b sky = result.rgb.at<cv::Vec3b>(2, 2);
  EXPECT_GT(sky[0], 100);  // blue channel of the sky colour
  EXPECT_EQ(result.depth_m.at<float>(2, 2), 0.0f);
  EXPECT_EQ(result.geom_id.at<int>(2, 2), -1);
  EXPECT_GT(result.depth_m.at<float>(24, 32), 0.8f);
}

TEST(Renderer, GeomColourAndPoseChangesShowInTheNextRender) {
  World world = World::FromXmlString(BoxXml());
  world.SetBodyPose("box", geometry::RigidTransform());
  Renderer renderer;
  const CameraView view{
      camera::PinholeCamera(SquarePixels(80, 60, 70, 39.5, 29.5)),
      LookAt(Eigen::Vector3d(0, 0, 1.0), Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY())};
  world.SetGeomRgba("box_geom", Eigen::Vector4d(0, 1, 0, 1));
  RenderResult result = renderer.Render(world, view);
  cv::Vec3b centre = result.rgb.at<cv::Vec3b>(30, 40);
  EXPECT_GT(centre[1], 100);
  EXPECT_LT(centre[2], 40);
  world.SetGeomRgba("box_geom", Eigen::Vector4d(1, 0, 0, 1));
  result = renderer.Render(world, view);
  centre = result.rgb.at<cv::Vec3b>(30, 40);
  EXPECT_GT(centre[2], 100);
  EXPECT_LT(centre[1], 40);
  // Moved 0.5 m along +x: out of this narrow view's centre.
  world.SetBodyPose("box", geometry::RigidTransform::FromRvecTvec(Eigen::Vector3d::Zero(),
                                                                  Eigen::Vector3d(0.5, 0, 0)));
  result = renderer.Render(world, view, AllOutputs());
  EXPECT_EQ(result.geom_id.at<int>(30, 40), -1);
}

TEST(Renderer, SitesAreHiddenUnlessTheirGroupIsDrawn) {
  World world = World::FromXmlString(
      "<mujoco><worldbody><body name=\"holder\"><site name=\"mark\" size=\"0.1\" group=\"0\"/>"
      "</body></worldbody></mujoco>");
  Renderer renderer;
  const CameraView view{camera::PinholeCamera(SquarePixels(40, 30, 40, 19.5, 14.5)),
                        LookAt(Eigen::Vector3d(0, -1, 0), Eigen::Vector3d::Zero())};
  RenderOptions options = AllOutputs();
  RenderResult result = renderer.Render(world, view, options);
  EXPECT_EQ(result.body_id.at<int>(15, 20), -1);
  options.site_groups[0] = true;
  result = renderer.Render(world, view, options);
  EXPECT_EQ(result.body_id.at<int>(15, 20), world.BodyId("holder"));
  EXPECT_EQ(result.geom_id.at<int>(15, 20), -1);
}

TEST(Renderer, AlternatingWorldsAndSizesGiveTheSameImages) {
  World box = World::FromXmlString(BoxXml());
  World dot = World::FromXmlString(DotXml(0.05));
  Renderer shared;
  const RenderResult first = shared.Render(box, ObliqueView(64, 48), AllOutputs());
  shared.Render(dot, ObliqueView(64, 48), AllOutputs());
  shared.Render(box, ObliqueView(320, 240), AllOutputs());  // grows the buffer
  const RenderResult again = shared.Render(box, ObliqueView(64, 48), AllOutputs());
  Renderer fresh;
  const RenderResult reference = fresh.Render(box, ObliqueView(64, 48), AllOutputs());
  for (const RenderResult* result : {&first, &again}) {
    EXPECT_EQ(cv::norm(result->rgb, reference.rgb, cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(result->depth_m, reference.depth_m, cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(result->geom_id, reference.geom_id, cv::NORM_INF), 0.0);
  }
  // A moved Renderer keeps working.
  Renderer moved = std::move(shared);
  EXPECT_NO_THROW(moved.Render(dot, ObliqueView(64, 48)));
}

TEST(Renderer, RejectsViewsMujocoCannotRender) {
  World world = World::FromXmlString(BoxXml());
  Renderer renderer;
  camera::Intrinsics k = SquarePixels(64, 48, 60, 31.5, 23.5);
  k.fy = 61.0;
  const CameraView view{camera::PinholeCamera(k), geometry::RigidTransform()};
  EXPECT_THROW(renderer.Render(world, view), std::invalid_argument);
  RendererConfig config;
  config.multisamples = -1;
  EXPECT_THROW(Renderer{config}, std::invalid_argument);
  config.multisamples = 4;
  config.max_scene_geoms = 0;
  EXPECT_THROW(Renderer{config}, std::invalid_argument);
}

TEST(Renderer, RenderingRaisesNoWarnings) {
  World world = World::FromXmlString(BoxXml());
  Renderer renderer;
  renderer.Render(world, ObliqueView(64, 48), AllOutputs());
  EXPECT_EQ(world.warning_count(), 0);
}

}  // namespace
}  // namespace graspose::sim
