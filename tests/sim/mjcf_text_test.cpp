#include "graspose/sim/mjcf_text.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

namespace graspose::sim {
namespace {

TEST(MjcfNumbers, SeparatesBySpacesWithRoundTripDigits) {
  EXPECT_EQ(MjcfNumbers({}), "");
  EXPECT_EQ(MjcfNumbers({0.5}), "0.5");
  EXPECT_EQ(MjcfNumbers({1.0, -2.0, 0.1}), "1 -2 0.10000000000000001");
}

TEST(MjcfPoseAttributes, WritesPositionAndQuaternionWxyz) {
  EXPECT_EQ(MjcfPoseAttributes(geometry::RigidTransform()), "pos=\"0 0 0\" quat=\"1 0 0 0\"");
  const geometry::RigidTransform X(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).matrix(),
                                   Eigen::Vector3d(0.25, -1.5, 2.0));
  const std::string text = MjcfPoseAttributes(X);
  EXPECT_EQ(text.substr(0, text.find(" quat=")), "pos=\"0.25 -1.5 2\"");
}

}  // namespace
}  // namespace graspose::sim
