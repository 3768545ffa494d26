// The baselines' viewpoints and the last-5 score.
#include "graspose/nbv/policy/baselines.h"

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include <cmath>
#include <stdexcept>
#include <vector>

#include "graspose/core/math.h"
#include "graspose/geometry/rotation.h"

namespace graspose::nbv {
namespace {

// Where `target` lands in the image of a camera at X_WT (normalised coordinates x/z, y/z).
Eigen::Vector2d Normalised(const geometry::RigidTransform& X_WT, const Eigen::Vector3d& target) {
  const Eigen::Vector3d p = X_WT.inverse() * target;
  EXPECT_GT(p.z(), 0.0);
  return Eigen::Vector2d(p.x() / p.z(), p.y() / p.z());
}

TEST(NbvBaselines, TheCentreWeighsTheObjectsByVolume) {
  ArmWorldConfig config;
  config.occluders = 2;
  const NbvScenario scenario = SampleScenario(config, 4);
  const Eigen::Vector3d centre = ObjectsCentre(scenario);
  double cube = std::pow(scenario.cube_size_m, 3), total = cube;
  Eigen::Vector3d sum = cube * scenario.X_WO.translation();
  for (const PlacedBox& box : scenario.occluders) {
    sum += 8 * box.half_extents.prod() * box.X_WB.translation();
    total += 8 * box.half_extents.prod();
  }
  EXPECT_TRUE(centre.isApprox(sum / total, 1e-12));
  EXPECT_TRUE(ObjectsCentre(SampleScenario(ArmWorldConfig{}, 4))
                  .isApprox(SampleScenario(ArmWorldConfig{}, 4).X_WO.translation(), 1e-12));
}

TEST(NbvBaselines, TopDownLooksStraightDownAtTheCentre) {
  ArmWorldConfig config;
  config.occluders = 1;
  const NbvScenario scenario = SampleScenario(config, 2);
  const geometry::RigidTransform view = TopDownView(scenario, 0.35);
  const Eigen::Vector3d centre = ObjectsCentre(scenario);
  EXPECT_NEAR(view.rotation().col(2).z(), -1.0, 1e-12);
  EXPECT_TRUE(view.translation().isApprox(centre + Eigen::Vector3d(0, 0, 0.35), 1e-12));
  EXPECT_NEAR(Normalised(view, centre).norm(), 0.0, 1e-9);
}

TEST(NbvBaselines, RandomViewsFaceTheCentreFromTheirShell) {
  ArmWorldConfig config;
  config.occluders = 2;
  const NbvScenario scenario = SampleScenario(config, 8);
  const Eigen::Vector3d centre = ObjectsCentre(scenario);
  core::Rng rng(3);
  const RandomViewRanges ranges;
  double min_azimuth = 10, max_azimuth = -10;
  for (int i = 0; i < 200; ++i) {
    const geometry::RigidTransform view = RandomView(scenario, rng, ranges);
    const Eigen::Vector3d offset = view.translation() - centre;
    EXPECT_GE(offset.norm(), ranges.min_distance_m - 1e-9);
    EXPECT_LE(offset.norm(), ranges.max_distance_m + 1e-9);
    const double elevation = core::Degrees(std::asin(offset.z() / offset.norm()));
    EXPECT_GE(elevation, ranges.min_elevation_deg - 1e-6);
    EXPECT_LE(elevation, ranges.max_elevation_deg + 1e-6);
    EXPECT_NEAR(Normalised(view, centre).norm(), 0.0, 1e-9);
    const double azimuth = std::atan2(offset.y(), offset.x());
    min_azimuth = std::min(min_azimuth, azimuth);
    max_azimuth = std::max(max_azimuth, azimuth);
  }
  EXPECT_LT(min_azimuth, -2.5);  // all round
  EXPECT_GT(max_azimuth, 2.5);
  core::Rng a(5), b(5);
  EXPECT_TRUE(RandomView(scenario, a).IsNearlyEqualTo(RandomView(scenario, b), 0.0, 0.0));
}

TEST(NbvBaselines, TheOrbitCirclesAtItsElevationFromTheRobotsSide) {
  const NbvScenario scenario = SampleScenario(ArmWorldConfig{}, 1);
  const Eigen::Vector3d centre = ObjectsCentre(scenario);
  const std::vector<geometry::RigidTransform> views = OrbitViews(scenario, 6, 0.3, 45.0);
  ASSERT_EQ(views.size(), 6u);
  for (const geometry::RigidTransform& view : views) {
    const Eigen::Vector3d offset = view.translation() - centre;
    EXPECT_NEAR(offset.norm(), 0.3, 1e-12);
    EXPECT_NEAR(offset.z(), 0.3 * std::sin(core::kPi / 4), 1e-12);
    EXPECT_NEAR(Normalised(view, centre).norm(), 0.0, 1e-9);
  }
  EXPECT_NEAR(views[0].translation().x(), centre.x(), 1e-12);  // first from -y
  EXPECT_LT(views[0].translation().y(), centre.y());
}

TEST(NbvBaselines, TheLastFiveAverageOverTheCubesSymmetry) {
  const Eigen::Matrix3d truth =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.2, 0.3, 1.0).normalized()).toRotationMatrix();
  const auto turn = [](int k) {
    return Eigen::AngleAxisd(0.5 * core::kPi * k, Eigen::Vector3d::UnitX()).toRotationMatrix();
  };
  // Symmetric readings of the truth average to it.
  EXPECT_NEAR(LastEstimatesError({truth * turn(1), truth * turn(3), truth, truth * turn(2)}, truth),
              0.0, 1e-9);
  // Only the last five count: an early wild estimate is forgotten.
  std::vector<Eigen::Matrix3d> estimates = {
      truth * Eigen::AngleAxisd(2.0, Eigen::Vector3d::UnitZ()).toRotationMatrix()};
  for (int i = 0; i < 5; ++i) {
    const double sign = i % 2 == 0 ? 1.0 : -1.0;
    estimates.push_back(truth *
                        Eigen::AngleAxisd(sign * 0.1, Eigen::Vector3d::UnitY()).toRotationMatrix() *
                        turn(i));
  }
  EXPECT_LT(LastEstimatesError(estimates, truth), 0.025);  // +-0.1 rad readings average out
  // With the wild one among them the mean moves away, but the good ones keep their
  // representatives (the anchor is the tightest, not the oldest).
  const double with_outlier = LastEstimatesError(estimates, truth, 6);
  EXPECT_GT(with_outlier, 0.1);
  EXPECT_LT(with_outlier, 0.6);
  EXPECT_THROW(LastEstimatesError({}, truth), std::invalid_argument);
}

}  // namespace
}  // namespace graspose::nbv
