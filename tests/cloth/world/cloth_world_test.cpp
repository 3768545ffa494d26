// The cloth world (cloth_world.h): the grid and its corners, a cloth that hangs to its length,
// grasps that hold, the camera's view, determinism, and the initial state's corner.
#include "graspose/cloth/world/cloth_world.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>

#include "graspose/cloth/world/cloth_texture.h"
#include "support/common/error_messages.h"

namespace graspose::cloth {
namespace {

using ::testing::HasSubstr;
using testing::MessageOf;

// A small, fast cloth for tests: 10 x 10 particles, 27 cm a side.
ClothWorldConfig SmallWorld() {
  ClothWorldConfig config;
  config.cloth.width_m = 0.27;
  config.cloth.height_m = 0.27;
  config.image_width_px = 128;
  config.image_height_px = 106;
  config.focal_px = 91.25;  // the Kinect One's field of view at a quarter of its size
  return config;
}

TEST(ClothSpec, DerivesTheGridAndRejectsBadSizes) {
  ClothSpec spec;
  EXPECT_EQ(spec.ParticlesX(), 15);
  EXPECT_EQ(spec.ParticlesY(), 15);
  spec.height_m = 0.6;
  EXPECT_EQ(spec.ParticlesY(), 21);
  spec.particle_spacing_m = 0.01;
  spec.height_m = 1.2;
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { spec.ValidateOrThrow(); }),
              HasSubstr("each side needs 4 to 40"));
  ClothSpec bad;
  bad.pattern = "tartan";
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { bad.ValidateOrThrow(); }),
              HasSubstr("\"tartan\""));
}

TEST(ClothTexture, PaintsTheHemBandOnEverySide) {
  ClothSpec spec;
  spec.hem_width_m = 0.02;
  const cv::Mat texture = ClothTexture(spec, 500.0);
  ASSERT_EQ(texture.cols, 210);
  const cv::Vec3b hem(static_cast<uint8_t>(std::lround(255 * spec.hem_rgb[2])),
                      static_cast<uint8_t>(std::lround(255 * spec.hem_rgb[1])),
                      static_cast<uint8_t>(std::lround(255 * spec.hem_rgb[0])));
  // 0.02 m at 500 px/m: 10 texels from each border are hem, the 11th is not.
  for (const cv::Point& p : {cv::Point(0, 100), cv::Point(9, 100), cv::Point(200, 100),
                             cv::Point(100, 0), cv::Point(100, 209)}) {
    EXPECT_EQ(texture.at<cv::Vec3b>(p), hem) << p;
  }
  for (const cv::Point& p : {cv::Point(10, 100), cv::Point(100, 100), cv::Point(100, 199)}) {
    EXPECT_NE(texture.at<cv::Vec3b>(p), hem) << p;
  }
}

TEST(ClothWorld, ACornerHeldClothHangsToItsDiagonalAndTheGraspHolds) {
  ClothWorld world(SmallWorld());
  EXPECT_EQ(world.particle_count(), 100);
  const Eigen::Vector3d hold(0, 0, 1.35);
  EXPECT_LT((world.ParticlePositions().col(0) - hold).norm(), 1e-9) << "particle (0, 0) starts "
                                                                       "under the holder";
  world.Grasp(Gripper::kHolder, world.CornerIndices()[0]);
  world.Settle(3.0);
  const Eigen::Matrix3Xd p = world.ParticlePositions();
  EXPECT_LT((p.col(0) - hold).norm(), 0.005) << "the holder keeps its corner";
  const double drop = hold.z() - p.col(world.CornerIndices()[2]).z();
  const double diagonal = std::sqrt(2.0) * 0.27;
  // The opposite corner hangs nearly a diagonal below: the length constraints stretch by ~1%
  // at most, and the sides' drape pulls it up a little (measured 0.92 of the diagonal).
  EXPECT_GT(drop, 0.85 * diagonal);
  EXPECT_LT(drop, 1.03 * diagonal);
  EXPECT_LT(p.row(2).minCoeff(), p.col(world.CornerIndices()[2]).z() + 0.01);
  EXPECT_EQ(world.warning_count(), 0);
}

// Bending (ClothSpec::bending_length_m): held by a corner, MuJoCo's limp grid hangs as a
// narrow rope of cloth; with the default bending length it opens sideways, as a towel does.
TEST(ClothWorld, BendingSpringsOpenTheHangingCloth) {
  const auto width = [](double bending_length_m) {
    ClothWorldConfig config = SmallWorld();
    config.cloth.bending_length_m = bending_length_m;
    // The thesis's initial position (a random point grasped, the lowest regrasped), for three
    // seeds: the mean horizontal extent, whichever way the hanging cloth faces.
    double sum = 0.0;
    for (uint64_t seed : {1, 2, 3}) {
      ClothWorld world(config);
      MakeInitialState(world, seed, 2.0);
      EXPECT_EQ(world.warning_count(), 0);
      const Eigen::Matrix3Xd p = world.ParticlePositions();
      sum += std::hypot(p.row(0).maxCoeff() - p.row(0).minCoeff(),
                        p.row(1).maxCoeff() - p.row(1).minCoeff());
    }
    return sum / 3.0;
  };
  const double limp = width(0.0), stiff = width(ClothSpec{}.bending_length_m);
  std::printf("mean width: limp %.3f m, bending length %.2f m: %.3f m\n", limp,
              ClothSpec{}.bending_length_m, stiff);
  // Measured: limp 0.217 m, default 0.308 m (the side is 0.27 m, the diagonal 0.38 m).
  EXPECT_GT(stiff, 1.3 * limp) << limp << " " << stiff;
}

// MoveGrippers moves both at once: they arrive together, at the slower one's pace.
TEST(ClothWorld, BothGrippersMoveTogether) {
  ClothWorld world(SmallWorld());
  const geometry::RigidTransform holder = world.X_WG(Gripper::kHolder);
  const geometry::RigidTransform free = world.X_WG(Gripper::kFree);
  const double t0 = world.time_s();
  world.MoveGrippers(
      geometry::RigidTransform(holder.rotation(),
                               holder.translation() + Eigen::Vector3d(0, 0, 0.1)),
      geometry::RigidTransform(free.rotation(), free.translation() - Eigen::Vector3d(0, 0, 0.25)));
  EXPECT_LT((world.X_WG(Gripper::kHolder).translation() - holder.translation() -
             Eigen::Vector3d(0, 0, 0.1))
                .norm(),
            1e-9);
  EXPECT_LT(
      (world.X_WG(Gripper::kFree).translation() - free.translation() + Eigen::Vector3d(0, 0, 0.25))
          .norm(),
      1e-9);
  // 0.25 m at 0.5 m/s: 0.5 s for both.
  EXPECT_NEAR(world.time_s() - t0, 0.25 / world.config().gripper_speed_m_per_s, 0.003);
}

TEST(ClothWorld, TheCameraSeesTheHangingClothAtItsDistance) {
  ClothWorld world(SmallWorld());
  world.Grasp(Gripper::kHolder, 0);
  world.Settle(2.0);
  const ClothFrame frame = world.Render();
  ASSERT_EQ(frame.depth_m.size(), cv::Size(128, 106));
  const int cloth_pixels = cv::countNonZero(frame.cloth_mask);
  EXPECT_GT(cloth_pixels, 200);
  const double mean_depth = cv::mean(frame.depth_m, frame.cloth_mask)[0];
  EXPECT_NEAR(mean_depth, 1.0, 0.1);
}

TEST(ClothWorld, TheSameCallsGiveTheSameStates) {
  const auto run = [] {
    ClothWorld world(SmallWorld());
    world.Grasp(Gripper::kHolder, 7);
    world.MoveGripper(Gripper::kHolder, geometry::RigidTransform(Eigen::Matrix3d::Identity(),
                                                                 Eigen::Vector3d(0.05, 0, 1.35)));
    world.Settle(0.5);
    return world.ParticlePositions();
  };
  EXPECT_EQ(run(), run());
}

TEST(MakeInitialState, RegraspsTheLowestPointAndHoldsItAtTheHoldingPoint) {
  ClothWorld world(SmallWorld());
  const InitialState state = MakeInitialState(world, 11, 2.0);
  EXPECT_EQ(world.Held(Gripper::kHolder), state.regrasped_particle);
  EXPECT_FALSE(world.Held(Gripper::kFree).has_value());
  EXPECT_LT((world.ParticlePositions().col(state.regrasped_particle) - Eigen::Vector3d(0, 0, 1.35))
                .norm(),
            0.01);
  EXPECT_EQ(world.warning_count(), 0);
}

}  // namespace
}  // namespace graspose::cloth
