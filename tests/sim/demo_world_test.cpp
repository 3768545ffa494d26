#include "graspose/sim/demo_world.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "graspose/io/image_io.h"
#include "graspose/io/json_config.h"
#include "graspose/sim/camera_view.h"
#include "graspose/sim/renderer.h"
#include "graspose/sim/world.h"
#include "support/common/temp_dir.h"

namespace graspose::sim {
namespace {

using ::testing::HasSubstr;

// Objects placed exactly at rest on the table stay put; contact penetration and solver creep
// over half a second move them by well under a millimetre and a tenth of a degree.
constexpr double kRestTranslationTolerance_m = 2e-3;
constexpr double kRestAngleTolerance_rad = 2e-3;
// Depth is written in whole millimetres: rounding loses up to 0.5 mm, the renderer < 0.1 mm.
constexpr double kDepthFileTolerance_m = 0.6e-3;

TEST(DemoWorld, LoadsWithoutWarningsAndObjectsRestOnTheTable) {
  World world = World::FromXmlString(DemoWorldXml());
  world.Step(250);  // 0.5 s
  EXPECT_EQ(world.warning_count(), 0);
  for (const DemoObject& object : DemoWorldObjects()) {
    const geometry::RigidTransform X_WO = world.X_WB(object.name);
    EXPECT_TRUE(
        X_WO.IsNearlyEqualTo(object.X_WO, kRestAngleTolerance_rad, kRestTranslationTolerance_m))
        << object.name << ": " << X_WO << " vs " << object.X_WO;
    EXPECT_EQ(world.GeomBodyId(world.GeomId(object.name + "_geom")), world.BodyId(object.name));
  }
  // The table top's upper face is at kDemoTableTopZ_m.
  const geometry::RigidTransform X_WTop = world.X_WGeom("table_top");
  EXPECT_NEAR(X_WTop.translation().z() + kDemoTableTopHalfExtents_m[2], kDemoTableTopZ_m, 1e-12);
  EXPECT_NO_THROW(world.X_WCamera(kDemoCameraName));
}

TEST(DemoWorld, ObjectsHaveDistinctNamesAndSizes) {
  const std::vector<DemoObject> objects = DemoWorldObjects();
  ASSERT_EQ(objects.size(), 4u);
  for (size_t i = 0; i < objects.size(); ++i) {
    EXPECT_GT(objects[i].size_m.x(), 0.0) << objects[i].name;
    for (size_t j = i + 1; j < objects.size(); ++j) EXPECT_NE(objects[i].name, objects[j].name);
  }
}

TEST(DemoWorld, ModelCameraViewSeesEveryObject) {
  World world = World::FromXmlString(DemoWorldXml());
  Renderer renderer;
  RenderOptions options;
  options.rgb = false;
  options.depth = false;
  options.segmentation = true;
  const RenderResult result =
      renderer.Render(world, ModelCameraView(world, kDemoCameraName, 160, 120), options);
  for (const DemoObject& object : DemoWorldObjects()) {
    EXPECT_GT(cv::countNonZero(result.body_id == world.BodyId(object.name)), 20) << object.name;
  }
}

TEST(RenderDemoWorld, WritesImagesMasksAndSceneDescription) {
  testing::TempDir dir;
  DemoRenderConfig config;
  config.width_px = 320;
  config.height_px = 240;
  const DemoRenderSummary summary = RenderDemoWorld(dir.path(), config);
  ASSERT_EQ(summary.files.size(), 3u + DemoWorldObjects().size());
  for (const auto& path : summary.files) EXPECT_TRUE(std::filesystem::exists(path)) << path;
  EXPECT_EQ(summary.warning_count, 0);

  const cv::Mat rgb = io::ReadColorImage(dir / "rgb.png");
  EXPECT_EQ(rgb.cols, 320);
  EXPECT_EQ(rgb.rows, 240);
  const cv::Mat depth_m = io::ReadDepthImage(dir / "depth.png");
  // The top row looks above the floor's far edge into the sky: no depth there.
  EXPECT_EQ(depth_m.at<float>(0, 160), 0.0f);

  // Depth at the table top's centre, against the plane z = kDemoTableTopZ_m along the pixel's
  // ray (if no object covers it).
  const camera::PinholeCamera pinhole(summary.intrinsics);
  const Eigen::Vector3d p_WCentre(0.0, 0.0, kDemoTableTopZ_m);
  const Eigen::Vector2d pixel = *pinhole.Project(summary.X_WC.inverse() * p_WCentre);
  const int col = static_cast<int>(std::lround(pixel.x()));
  const int row = static_cast<int>(std::lround(pixel.y()));
  const Eigen::Vector3d ray_W =
      summary.X_WC.rotation() * pinhole.Unproject(Eigen::Vector2d(col, row));
  const Eigen::Vector3d& p_WC = summary.X_WC.translation();
  const double expected_z = (kDemoTableTopZ_m - p_WC.z()) / ray_W.z();  // ray (x, y, 1) in C
  EXPECT_NEAR(depth_m.at<float>(row, col), expected_z, kDepthFileTolerance_m);

  const nlohmann::json scene = io::ReadJsonFile(dir / "scene.json");
  EXPECT_EQ(scene.at("camera").at("width_px"), 320);
  EXPECT_DOUBLE_EQ(scene.at("camera").at("cam_K")[2].get<double>(), 159.5);
  ASSERT_EQ(scene.at("objects").size(), DemoWorldObjects().size());
  for (const auto& object : scene.at("objects")) {
    const std::string name = object.at("name");
    EXPECT_GT(object.at("visible_pixels").get<int>(), 50) << name;
    EXPECT_EQ(object.at("visible_pixels").get<int>(), summary.visible_pixels.at(name));
    const cv::Mat mask = io::ReadMask(dir / ("mask_" + name + ".png"));
    EXPECT_EQ(cv::countNonZero(mask), summary.visible_pixels.at(name));
  }
  EXPECT_EQ(DemoRenderConfigFromJson(scene.at("config"), "scene.json").width_px, 320);
}

TEST(DemoRenderConfig, RoundTripsThroughJsonAndRejectsUnknownFields) {
  DemoRenderConfig config;
  config.width_px = 101;
  config.fov_y_deg = 60.5;
  config.camera_target_m = {0.1, 0.2, 0.3};
  const DemoRenderConfig back = DemoRenderConfigFromJson(ToJson(config), "test");
  EXPECT_EQ(back.width_px, 101);
  EXPECT_EQ(back.height_px, config.height_px);
  EXPECT_DOUBLE_EQ(back.fov_y_deg, 60.5);
  EXPECT_EQ(back.camera_target_m, config.camera_target_m);
  EXPECT_EQ(back.camera_position_m, config.camera_position_m);
  EXPECT_DOUBLE_EQ(back.settle_time_s, config.settle_time_s);

  nlohmann::json json = ToJson(config);
  json["widht_px"] = 3;
  try {
    DemoRenderConfigFromJson(json, "render.json");
    ADD_FAILURE() << "unknown field accepted";
  } catch (const std::invalid_argument& error) {
    EXPECT_THAT(error.what(), HasSubstr("\"widht_px\""));
  }
  json = ToJson(config);
  json["height_px"] = 2;
  try {
    DemoRenderConfigFromJson(json, "render.json");
    ADD_FAILURE() << "height 2 accepted";
  } catch (const std::invalid_argument& error) {
    EXPECT_THAT(error.what(), HasSubstr("render.json: DemoRenderConfig: height_px (2)"));
  }
}

TEST(DemoRenderConfig, ValidateNamesTheBadField) {
  DemoRenderConfig config;
  EXPECT_NO_THROW(config.ValidateOrThrow());
  config.fov_y_deg = 180.0;
  EXPECT_THROW(config.ValidateOrThrow(), std::invalid_argument);
  config = DemoRenderConfig();
  config.settle_time_s = -1.0;
  EXPECT_THROW(config.ValidateOrThrow(), std::invalid_argument);
  config = DemoRenderConfig();
  config.camera_target_m = config.camera_position_m;
  EXPECT_THROW(config.ValidateOrThrow(), std::invalid_argument);
  config = DemoRenderConfig();
  config.camera_target_m = {config.camera_position_m[0], config.camera_position_m[1], 0.0};
  EXPECT_THROW(config.ValidateOrThrow(), std::invalid_argument);  // straight down
}

}  // namespace
}  // namespace graspose::sim
