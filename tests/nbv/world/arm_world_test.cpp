// The next-best-view arm world: the scenario sampler, IK, collisions, rendering, determinism.
#include "graspose/nbv/world/arm_world.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <stdexcept>
#include <string>

#include "graspose/core/math.h"
#include "graspose/geometry/rotation.h"

namespace graspose::nbv {
namespace {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using ::testing::HasSubstr;

// One world for the tests of this file (building it compiles the MJCF and solves home).
ArmWorld& SharedWorld() {
  static ArmWorld* world = new ArmWorld(ArmWorldConfig{});
  return *world;
}

TEST(NbvScenario, TheRedFaceIsNeverUpOrDownAndEveryRestingFaceOccurs) {
  ArmWorldConfig config;
  std::set<int> up_faces;
  for (uint64_t seed = 0; seed < 400; ++seed) {
    const NbvScenario scenario = SampleScenario(config, seed);
    EXPECT_NEAR(scenario.red_normal_W().z(), 0.0, 1e-9) << "seed " << seed;
    const Eigen::Matrix3d& R = scenario.X_WO.rotation();
    EXPECT_TRUE(geometry::IsRotation(R));
    // Which local axis points up: one of +-y, +-z (never +-x, the red face's).
    const Eigen::Vector3d up_local = R.transpose() * Eigen::Vector3d::UnitZ();
    int axis = 0;
    up_local.cwiseAbs().maxCoeff(&axis);
    EXPECT_NEAR(std::abs(up_local[axis]), 1.0, 1e-9);
    EXPECT_NE(axis, 0);
    up_faces.insert(axis * (up_local[axis] > 0 ? 1 : -1));
    const Eigen::Vector3d p = scenario.X_WO.translation();
    EXPECT_NEAR(p.z(), kTableTopZ + config.cube_size_m / 2, 1e-12);
    EXPECT_LE(std::abs(p.x()), config.cube_range_x_m);
    EXPECT_GE(p.y(), config.cube_min_y_m);
    EXPECT_LE(p.y(), config.cube_max_y_m);
    EXPECT_TRUE(scenario.occluders.empty());
  }
  EXPECT_EQ(up_faces, (std::set<int>{-2, -1, 1, 2}));
  EXPECT_EQ(ToJson(SampleScenario(config, 7)), ToJson(SampleScenario(config, 7)));
  EXPECT_NE(ToJson(SampleScenario(config, 7)), ToJson(SampleScenario(config, 8)));
}

TEST(NbvScenario, OneOccluderStandsBetweenTheCubeAndTheRobot) {
  ArmWorldConfig config;
  config.occluders = 1;
  const Eigen::Vector2d base(0.0, config.base_y_m);
  for (uint64_t seed = 0; seed < 200; ++seed) {
    const NbvScenario scenario = SampleScenario(config, seed);
    ASSERT_EQ(scenario.occluders.size(), 1u);
    const PlacedBox& box = scenario.occluders[0];
    const Eigen::Vector2d cube = scenario.X_WO.translation().head<2>();
    const Eigen::Vector2d centre = box.X_WB.translation().head<2>();
    const Eigen::Vector2d to_base = (base - cube).normalized();
    const Eigen::Vector2d to_box = (centre - cube).normalized();
    EXPECT_NEAR(to_base.dot(to_box), 1.0, 1e-9) << "seed " << seed;  // on the line
    const double distance = (centre - cube).norm();
    EXPECT_GE(distance, config.occluder_min_distance_m - 1e-12);
    EXPECT_LE(distance, config.occluder_max_distance_m + 1e-12);
    EXPECT_LT((centre - base).norm(), (cube - base).norm());  // nearer the robot
    EXPECT_NEAR(box.X_WB.translation().z(), kTableTopZ + box.half_extents.z(), 1e-12);
    EXPECT_GE(box.half_extents.minCoeff(), config.occluder_min_half_xy_m - 1e-12);
    EXPECT_GE(distance,
              box.half_extents.head<2>().norm() + std::sqrt(2.0) * config.cube_size_m / 2);
  }
}

TEST(NbvScenario, TwoOccludersGoAroundWithoutOverlapping) {
  ArmWorldConfig config;
  config.occluders = 2;
  int behind = 0;
  for (uint64_t seed = 0; seed < 200; ++seed) {
    const NbvScenario scenario = SampleScenario(config, seed);
    ASSERT_EQ(scenario.occluders.size(), 2u);
    const Eigen::Vector2d cube = scenario.X_WO.translation().head<2>();
    const Eigen::Vector2d a = scenario.occluders[0].X_WB.translation().head<2>();
    const Eigen::Vector2d b = scenario.occluders[1].X_WB.translation().head<2>();
    const double ra = scenario.occluders[0].half_extents.head<2>().norm();
    const double rb = scenario.occluders[1].half_extents.head<2>().norm();
    EXPECT_GE((a - b).norm(), ra + rb);
    EXPECT_GE((b - cube).norm(), rb + std::sqrt(2.0) * config.cube_size_m / 2);
    EXPECT_LE(std::abs(b.x()) + rb, kTableHalfX);
    EXPECT_LE(std::abs(b.y()) + rb, kTableHalfY);
    // "Anywhere around": the second box is often on the far side from the robot.
    if ((b - cube).y() > 0) ++behind;
  }
  EXPECT_GT(behind, 40);
  EXPECT_LT(behind, 160);
}

TEST(ArmWorld, StartsLookingStraightDownAtHomeWithoutContacts) {
  ArmWorld& world = SharedWorld();
  world.Reset(uint64_t{3});
  const geometry::RigidTransform X = world.X_WT();
  EXPECT_NEAR(X.rotation().col(2).z(), -1.0, 1e-5);  // optical axis down
  EXPECT_NEAR(X.translation().z(), kTableTopZ + world.config().home_height_m, 1e-3);
  EXPECT_NEAR(X.translation().y(), world.config().home_y_m, 1e-3);
  EXPECT_EQ(world.steps(), 0);
  const ArmStep step = world.Step(Vector6d::Zero());
  EXPECT_FALSE(step.collided);
  EXPECT_TRUE(step.contacts.empty()) << step.contacts.front();
  EXPECT_TRUE(world.joint_velocities().isZero());
}

TEST(ArmWorld, ServoingReachesReachableViewsWithinToleranceAndRespectsLimits) {
  ArmWorld& world = SharedWorld();
  world.Reset(uint64_t{5});
  const Eigen::Vector3d cube = world.scenario().X_WO.translation();
  // One viewpoint from above, then three 30 cm from the cube at 45 deg elevation.
  const std::vector<Eigen::Vector3d> offsets = {
      {0.0, 0.0, 0.3}, {0.0, -0.21, 0.21}, {0.21, 0.0, 0.21}, {-0.21, 0.0, 0.21}};
  for (const Eigen::Vector3d& offset : offsets) {
    const geometry::RigidTransform goal = ViewPose(cube + offset, cube);
    int steps = 0;
    for (; steps < 200; ++steps) {
      const geometry::RigidTransform X = world.X_WT();
      if ((X.translation() - goal.translation()).norm() < 1e-3 &&
          geometry::GeodesicAngle(X.rotation(), goal.rotation()) < core::Radians(0.1)) {
        break;
      }
      const ArmStep step = world.Step(PoseServo(X, goal, world.config()));
      ASSERT_FALSE(step.collided) << "offset " << offset.transpose();
      const Vector6d q = world.joint_positions();
      EXPECT_TRUE((q.array() >= world.lower_limits().array()).all());
      EXPECT_TRUE((q.array() <= world.upper_limits().array()).all());
    }
    EXPECT_LT(steps, 200) << "did not reach the view from " << offset.transpose();
    // The cube is in the middle of the image.
    const sim::CameraView view = world.WristView();
    const Eigen::Vector3d p_C = view.X_WC.inverse() * cube;
    EXPECT_NEAR(p_C.x() / p_C.z(), 0.0, 0.01);
    EXPECT_NEAR(p_C.y() / p_C.z(), 0.0, 0.01);
  }
  // IK of a pose far out of reach does not claim success and stays within the limits.
  const auto [q, reached] = world.SolveIk(ViewPose(Eigen::Vector3d(2.0, 2.0, 2.0), cube), 100);
  EXPECT_FALSE(reached);
  EXPECT_TRUE((q.array() >= world.lower_limits().array()).all());
  EXPECT_TRUE((q.array() <= world.upper_limits().array()).all());
}

TEST(ArmWorld, OneStepMovesTheToolByTheCommandedDelta) {
  ArmWorld& world = SharedWorld();
  world.Reset(uint64_t{1});
  const geometry::RigidTransform before = world.X_WT();
  Vector6d action = Vector6d::Zero();
  action << 0.5, -1.0, 0.25, 0.0, 0.0, 1.0;
  world.Step(action);
  const geometry::RigidTransform after = world.X_WT();
  const double t = world.config().max_translation_m;
  EXPECT_NEAR(
      (after.translation() - before.translation() - Eigen::Vector3d(0.5 * t, -t, 0.25 * t)).norm(),
      0.0, 1.5e-3);
  const Eigen::Vector3d rotation =
      geometry::LogSO3(after.rotation() * before.rotation().transpose());
  EXPECT_NEAR((rotation - Eigen::Vector3d(0, 0, world.config().max_rotation_rad)).norm(), 0.0,
              2e-3);
  EXPECT_GT(world.joint_velocities().norm(), 0.0);
  EXPECT_THROW(world.Step(Vector6d::Constant(NAN)), std::invalid_argument);
}

TEST(ArmWorld, TheArmStopsAtTheTableInsteadOfGoingThrough) {
  ArmWorld& world = SharedWorld();
  world.Reset(uint64_t{2});
  Vector6d down = Vector6d::Zero();
  down[2] = -1.0;
  bool collided = false;
  for (int i = 0; i < 60 && !collided; ++i) collided = world.Step(down).collided;
  EXPECT_TRUE(collided);
  // The camera never went below the table top.
  EXPECT_GT(world.X_WT().translation().z(), kTableTopZ);
  const Vector6d before = world.joint_positions();
  const ArmStep again = world.Step(down);
  EXPECT_TRUE(again.collided);
  ASSERT_FALSE(again.contacts.empty());
  EXPECT_THAT(again.contacts, ::testing::Contains(::testing::HasSubstr("table_top")));
  EXPECT_EQ(world.joint_positions(), before);  // the refused move left the arm where it was
  EXPECT_TRUE(world.joint_velocities().isZero());
}

// A box set to its size at reset collides at that size (SetGeomSize updates the broadphase's
// bounding radius), with no margin to hide a stale one.
TEST(ArmWorld, AnOccluderStopsTheArmAtItsResizedSurface) {
  ArmWorldConfig config;
  config.object_margin_m = 0.0;
  ArmWorld world(config);
  NbvScenario scenario = SampleScenario(config, 1);
  PlacedBox box;
  box.half_extents = Eigen::Vector3d(0.08, 0.08, 0.15);  // larger than the MJCF's 5 cm box
  const Eigen::Vector3d below = world.X_WT().translation() - Eigen::Vector3d(0, 0, 0.2);
  box.X_WB = geometry::RigidTransform(
      Eigen::Matrix3d::Identity(),
      Eigen::Vector3d(below.x(), below.y(), kTableTopZ + box.half_extents.z()));
  scenario.occluders = {box};
  world.Reset(scenario);
  Vector6d down = Vector6d::Zero();
  down[2] = -1.0;
  ArmStep step;
  int steps = 0;
  for (; steps < 40 && !step.collided; ++steps) step = world.Step(down);
  ASSERT_TRUE(step.collided);
  EXPECT_THAT(step.contacts, ::testing::Contains(::testing::HasSubstr("occluder_0_box")));
  // It stopped on the box's top (0.30 m above the table), not on the 10 cm box of the MJCF.
  EXPECT_GT(world.X_WT().translation().z(), kTableTopZ + 2 * box.half_extents.z());
  EXPECT_LT(world.X_WT().translation().z(), kTableTopZ + 2 * box.half_extents.z() + 0.12);
}

TEST(ArmWorld, AnEpisodeIsDeterministicForASeed) {
  ArmWorldConfig config;
  config.occluders = 2;
  config.image_width_px = 64;
  config.image_height_px = 48;
  const auto run = [&](ArmWorld& world) {
    world.Reset(uint64_t{11});
    std::vector<double> trace;
    for (int i = 0; i < 15; ++i) {
      Vector6d action;
      for (int k = 0; k < 6; ++k) action[k] = std::sin(0.7 * i + k);
      world.Step(action);
      for (int k = 0; k < 6; ++k) trace.push_back(world.joint_positions()[k]);
    }
    sim::RenderOptions options;
    options.segmentation = true;
    const sim::RenderResult image = world.RenderWrist(options);
    return std::make_pair(trace, cv::sum(image.rgb)[0] + cv::sum(image.depth_m)[0]);
  };
  ArmWorld a(config);
  ArmWorld b(config);
  const auto first = run(a);
  EXPECT_EQ(first, run(b));
  EXPECT_EQ(first, run(a));  // a reset starts over exactly
}

TEST(ArmWorld, TheWristCameraSeesTheCubeFromAboveAndTheSceneViewRenders) {
  ArmWorld& world = SharedWorld();
  world.Reset(uint64_t{4});
  const Eigen::Vector3d cube = world.scenario().X_WO.translation();
  const auto [q, reached] = world.SolveIk(ViewPose(cube + Eigen::Vector3d(0, -0.2, 0.2), cube));
  ASSERT_TRUE(reached);
  world.SetJoints(q);
  sim::RenderOptions options;
  options.segmentation = true;
  const sim::RenderResult image = world.RenderWrist(options);
  ASSERT_EQ(image.rgb.cols, world.config().image_width_px);
  int cube_pixels = 0;
  for (int r = 0; r < image.body_id.rows; ++r) {
    for (int c = 0; c < image.body_id.cols; ++c) {
      cube_pixels += image.body_id.at<int>(r, c) == world.target_body_id();
    }
  }
  // A 6 cm cube 28 cm away fills about (0.06 / 0.28 * 111 px)^2 = 570 px of the 128 x 128 image.
  EXPECT_GT(cube_pixels, 300);
  const float centre_depth = image.depth_m.at<float>(64, 64);
  EXPECT_NEAR(centre_depth, std::sqrt(0.08) - 0.03, 0.03);
  const cv::Mat scene = world.RenderScene(160, 120);
  EXPECT_EQ(scene.cols, 160);
}

TEST(ArmWorldConfig, BadValuesAreNamed) {
  const auto message = [](const nlohmann::json& json) -> std::string {
    try {
      ArmWorldConfigFromJson(json, "nbv.json");
    } catch (const std::invalid_argument& error) {
      return error.what();
    }
    return "no error";
  };
  EXPECT_THAT(message({{"horizon", 0}}), HasSubstr("horizon must be >= 1 step, got 0"));
  EXPECT_THAT(message({{"max_translation_m", 0.0}}),
              HasSubstr("max_translation_m must be in (0, 0.2]"));
  EXPECT_THAT(message({{"max_rotation_rad", -0.1}}),
              HasSubstr("max_rotation_rad must be in (0, 0.5]"));
  EXPECT_THAT(message({{"occluders", 3}}), HasSubstr("occluders must be 0, 1 or 2, got 3"));
}

}  // namespace
}  // namespace graspose::nbv
