// The studio (studio.h): looks drawn within their ranges and the same for a seed, black-body
// colours, a studio MuJoCo loads with its named table and lights, and seeded image noise.
#include "graspose/sim/studio.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "graspose/sim/world.h"

namespace graspose::sim {
namespace {

using ::testing::HasSubstr;

TEST(DrawStudioLook, IsTheSameForASeedAndStaysInItsRanges) {
  StudioLookRanges ranges;
  std::set<std::string> patterns;
  for (uint64_t seed = 0; seed < 40; ++seed) {
    const StudioLook look = DrawStudioLook(ranges, core::Rng(seed));
    const StudioLook again = DrawStudioLook(ranges, core::Rng(seed));
    EXPECT_EQ(look.key_light_direction_W, again.key_light_direction_W);
    EXPECT_EQ(look.table_rgb, again.table_rgb);
    EXPECT_GE(look.light_intensity, ranges.light_intensity_range[0]);
    EXPECT_LE(look.light_intensity, ranges.light_intensity_range[1]);
    EXPECT_GE(look.light_temperature_k, ranges.light_temperature_range_k[0]);
    EXPECT_LE(look.light_temperature_k, ranges.light_temperature_range_k[1]);
    const double elevation_deg = std::asin(-look.key_light_direction_W.z()) * 180.0 / M_PI;
    EXPECT_GE(elevation_deg, ranges.light_elevation_range_deg[0] - 1e-9);
    EXPECT_LE(elevation_deg, ranges.light_elevation_range_deg[1] + 1e-9);
    EXPECT_NEAR(look.fill_light_direction_W.norm(), 1.0, 1e-12);
    patterns.insert(look.table_pattern);
  }
  EXPECT_EQ(patterns.size(), 3u) << "every table pattern is drawn in 40 sessions";
  ranges.vary_table = false;
  EXPECT_EQ(DrawStudioLook(ranges, core::Rng(3)).table_pattern, "plain");
}

TEST(ColourOfTemperature, IsWarmBelowDaylightAndCoolAbove) {
  const Eigen::Vector3d candle = ColourOfTemperature(1900);
  const Eigen::Vector3d daylight = ColourOfTemperature(6600);
  const Eigen::Vector3d sky = ColourOfTemperature(12000);
  EXPECT_DOUBLE_EQ(candle.maxCoeff(), 1.0);
  EXPECT_GT(candle.x(), candle.z() + 0.5);
  EXPECT_NEAR(daylight.minCoeff(), 1.0, 0.03);
  EXPECT_GT(sky.z(), sky.x());
  // White balance keeps a little of the tint.
  const Eigen::Vector3d balanced = WhiteBalancedLightColour(1900);
  EXPECT_DOUBLE_EQ(balanced.maxCoeff(), 1.0);
  EXPECT_GT(balanced.z(), candle.z());
  EXPECT_LT(balanced.z(), 1.0);
}

TEST(AddStudio, BuildsLightsFloorAndTableThatMuJoCoLoads) {
  for (const char* pattern : {"plain", "speckled", "checkered"}) {
    StudioLook look;
    look.table_pattern = pattern;
    SceneBuilder scene("studio");
    AddStudio(scene, look, StudioOptions{});
    const std::string xml = scene.ToXml();
    EXPECT_THAT(xml, HasSubstr("<light name=\"key\" directional=\"true\""));
    World world = World::FromXmlString(xml);
    EXPECT_GE(world.GeomId("table_top"), 0) << pattern;
    EXPECT_GE(world.GeomId("table_leg_3"), 0) << pattern;
    EXPECT_GE(world.GeomId("floor"), 0) << pattern;
  }
}

TEST(AddImageNoise, IsSeededAndHasTheAskedSpread) {
  cv::Mat a(64, 64, CV_8UC3, cv::Scalar::all(128));
  cv::Mat b = a.clone();
  cv::Mat c = a.clone();
  AddImageNoise(a, 4.0, 7);
  AddImageNoise(b, 4.0, 7);
  AddImageNoise(c, 4.0, 8);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a, c, cv::NORM_INF), 0.0);
  cv::Scalar mean, stddev;
  cv::meanStdDev(a.reshape(1), mean, stddev);
  EXPECT_NEAR(mean[0], 128.0, 0.5);
  EXPECT_NEAR(stddev[0], 4.0, 0.4);  // rounding to whole grey levels adds ~1/12
  cv::Mat untouched(4, 4, CV_8UC3, cv::Scalar::all(9));
  AddImageNoise(untouched, 0.0, 1);
  EXPECT_EQ(cv::countNonZero(untouched.reshape(1) != 9), 0);
}

}  // namespace
}  // namespace graspose::sim
