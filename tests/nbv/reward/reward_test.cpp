// The reward's terms on hand-made scenes: the red face in view or not, an occluder in front, a
// contact; the symmetric rotation error; eq. 5.1's sum.
#include "graspose/nbv/reward/reward.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include <cmath>
#include <stdexcept>
#include <string>

#include "graspose/core/math.h"

namespace graspose::nbv {
namespace {

using ::testing::HasSubstr;

ArmWorld& SharedWorld() {
  static ArmWorld* world = new ArmWorld(ArmWorldConfig{});
  return *world;
}

// The cube at (0, 0) on the table, red face towards +x; optionally a tall box at `box_xy`.
NbvScenario HandMade(bool with_box, Eigen::Vector2d box_xy = Eigen::Vector2d(-0.12, 0.0)) {
  NbvScenario scenario;
  scenario.cube_size_m = 0.06;
  scenario.X_WO = geometry::RigidTransform(Eigen::Matrix3d::Identity(),
                                           Eigen::Vector3d(0.0, 0.0, kTableTopZ + 0.03));
  if (with_box) {
    PlacedBox box;
    box.half_extents = Eigen::Vector3d(0.02, 0.05, 0.09);
    box.X_WB = geometry::RigidTransform(Eigen::Matrix3d::Identity(),
                                        Eigen::Vector3d(box_xy.x(), box_xy.y(), kTableTopZ + 0.09));
    scenario.occluders.push_back(box);
  }
  return scenario;
}

// Moves the camera to look at the cube from `offset` and measures what it sees.
CubeVisibility LookFrom(ArmWorld& world, const Eigen::Vector3d& offset) {
  const Eigen::Vector3d cube = world.scenario().X_WO.translation();
  const auto [q, reached] = world.SolveIk(ViewPose(cube + offset, cube));
  EXPECT_TRUE(reached) << "offset " << offset.transpose();
  world.SetJoints(q);
  const sim::RenderResult image = world.RenderWrist();
  return MeasureVisibility(world.scenario(), world.WristView(), image.depth_m, RewardConfig{});
}

TEST(NbvReward, TheRedFaceIsSeenFromItsSideAndNotFromTheOther) {
  ArmWorld& world = SharedWorld();
  world.Reset(HandMade(false));
  const CubeVisibility red_side = LookFrom(world, Eigen::Vector3d(0.22, -0.1, 0.15));
  const CubeVisibility blue_side = LookFrom(world, Eigen::Vector3d(-0.22, -0.1, 0.15));
  EXPECT_GT(red_side.red_fraction, 0.6);
  EXPECT_EQ(blue_side.red_fraction, 0.0);
  // Three faces show from both (a side, the front, the top): about the same fraction.
  EXPECT_GT(red_side.fraction, 0.25);
  EXPECT_NEAR(red_side.fraction, blue_side.fraction, 0.1);
  EXPECT_LE(red_side.fraction, 0.5);
}

TEST(NbvReward, AnOccluderInFrontHidesTheCube) {
  ArmWorld& world = SharedWorld();
  const Eigen::Vector3d from(-0.3, 0.0, 0.1);
  world.Reset(HandMade(false));
  const CubeVisibility open = LookFrom(world, from);
  world.Reset(HandMade(true));
  const CubeVisibility hidden = LookFrom(world, from);
  EXPECT_GT(open.fraction, 0.15);
  EXPECT_LT(hidden.fraction, 0.2 * open.fraction);
  // The gain term rewards the view that uncovers it.
  const RewardTerms uncover =
      CombineReward(0.0, open.fraction, hidden.fraction, 0.0, RewardConfig{});
  EXPECT_GT(uncover.ig, 0.1);
  EXPECT_NEAR(uncover.total, 2.0 * uncover.ig, 1e-12);
}

TEST(NbvReward, ClosenessAndAContactArePenalised) {
  ArmWorld& world = SharedWorld();
  world.Reset(HandMade(true, Eigen::Vector2d(0.0, -0.2)));
  const RewardConfig config;
  // Far from everything: nothing.
  const Eigen::Vector3d cube = world.scenario().X_WO.translation();
  auto [far, reached_far] = world.SolveIk(ViewPose(cube + Eigen::Vector3d(0.0, 0.0, 0.3), cube));
  ASSERT_TRUE(reached_far);
  world.SetJoints(far);
  EXPECT_EQ(ProximityPenalty(world, ArmStep{}, config), 0.0);
  // The camera 3 cm above the occluder's top: inside the clearance.
  const Eigen::Vector3d top =
      world.scenario().occluders[0].X_WB.translation() + Eigen::Vector3d(0, 0, 0.09 + 0.03);
  auto [near, reached_near] = world.SolveIk(ViewPose(top, top - Eigen::Vector3d(0, 0, 1)));
  ASSERT_TRUE(reached_near);
  world.SetJoints(near);
  const double close = ProximityPenalty(world, ArmStep{}, config);
  EXPECT_GT(close, 0.0);
  // Pushing down into it: the move is refused and costs the collision penalty on top.
  Eigen::Matrix<double, 6, 1> down = Eigen::Matrix<double, 6, 1>::Zero();
  down[2] = -1.0;
  ArmStep step;
  for (int i = 0; i < 10 && !step.collided; ++i) step = world.Step(down);
  ASSERT_TRUE(step.collided);
  EXPECT_GE(ProximityPenalty(world, step, config), config.collision_penalty + close * 0.5);
  // A clearance beyond what MuJoCo reports is refused.
  RewardConfig wide;
  wide.clearance_m = 0.1;
  EXPECT_THROW(ProximityPenalty(world, step, wide), std::invalid_argument);
}

TEST(NbvReward, TheRotationErrorIgnoresTheCubesTurnsAboutTheRedFace) {
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const auto about = [](const Eigen::Vector3d& axis, double angle) {
    return Eigen::AngleAxisd(angle, axis).toRotationMatrix();
  };
  EXPECT_NEAR(CubeRotationError(R, R * about(Eigen::Vector3d::UnitX(), 0.5 * core::kPi)), 0.0,
              1e-9);
  EXPECT_NEAR(CubeRotationError(R, R * about(Eigen::Vector3d::UnitX(), core::kPi)), 0.0, 1e-9);
  EXPECT_NEAR(CubeRotationError(R, R * about(Eigen::Vector3d::UnitZ(), 0.5 * core::kPi)),
              0.5 * core::kPi, 1e-9);
  EXPECT_NEAR(CubeRotationError(R, R * about(Eigen::Vector3d::UnitX(), 0.6 * core::kPi)),
              0.1 * core::kPi, 1e-9);
}

TEST(NbvReward, WeightsCombineAndANegativeWeightIsNamed) {
  RewardConfig config;
  config.k_re = 2.0;
  config.k_ig = 3.0;
  config.k_d = 0.5;
  const RewardTerms terms = CombineReward(0.4, 0.3, 0.1, 1.0, config);
  EXPECT_NEAR(terms.total, -0.8 + 0.6 - 0.5, 1e-12);
  try {
    RewardConfigFromJson(nlohmann::json{{"k_ig", -1.0}}, "reward.json");
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& error) {
    EXPECT_THAT(error.what(), HasSubstr("k_ig must be finite and >= 0, got -1"));
  }
}

}  // namespace
}  // namespace graspose::nbv
