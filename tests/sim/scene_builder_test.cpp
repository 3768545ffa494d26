// The scene builder (scene_builder.h): exact MJCF text, attributes in order and replaced in
// place, sections in MJCF's order, and a model MuJoCo loads.
#include "graspose/sim/scene_builder.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <stdexcept>

#include "graspose/sim/world.h"

namespace graspose::sim {
namespace {

using ::testing::HasSubstr;

TEST(MjcfElement, WritesAttributesInOrderAndChildrenIndented) {
  MjcfElement body("body");
  body.Set("name", "gripper").Set("pos", {0.5, 0, 1.25});
  body.Add("geom").Set("type", "sphere").Set("size", 0.02).Set("group", 3);
  body.Set("name", "left_gripper");  // replaced where it stood
  EXPECT_EQ(body.ToXml(2),
            "  <body name=\"left_gripper\" pos=\"0.5 0 1.25\">\n"
            "    <geom type=\"sphere\" size=\"0.02\" group=\"3\"/>\n"
            "  </body>\n");
  EXPECT_EQ(MjcfElement("site").SetBool("active", false).ToXml(), "<site active=\"false\"/>\n");
  EXPECT_EQ(MjcfElement("geom").Set("size", 0.1).ToXml(), "<geom size=\"0.10000000000000001\"/>\n");
  EXPECT_THROW(MjcfElement("geom").Set("name", "a\"b"), std::invalid_argument);
}

TEST(MjcfElement, SetPoseWritesPositionAndQuaternionWxyz) {
  const geometry::RigidTransform X(Eigen::Matrix3d::Identity(), Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(MjcfElement("body").SetPose(X).ToXml(), "<body pos=\"1 2 3\" quat=\"1 0 0 0\"/>\n");
}

TEST(SceneBuilder, PutsSectionsInMjcfOrderWhateverTheOrderOfUse) {
  SceneBuilder scene("test");
  scene.worldbody().Add("geom").Set("name", "floor").Set("type", "plane").Set("size", "1 1 0.1");
  scene.asset().Add("material").Set("name", "red").Set("rgba", "1 0 0 1");
  scene.compiler().Set("angle", "radian");
  EXPECT_EQ(scene.ToXml(),
            "<mujoco model=\"test\">\n"
            "  <compiler angle=\"radian\"/>\n"
            "  <asset>\n"
            "    <material name=\"red\" rgba=\"1 0 0 1\"/>\n"
            "  </asset>\n"
            "  <worldbody>\n"
            "    <geom name=\"floor\" type=\"plane\" size=\"1 1 0.1\"/>\n"
            "  </worldbody>\n"
            "</mujoco>\n");
}

TEST(SceneBuilder, BuildsAModelMuJoCoLoads) {
  SceneBuilder scene("falling_box");
  MjcfElement& box = scene.worldbody().Add("body").Set("name", "box").Set("pos", {0, 0, 1});
  box.Add("freejoint");
  box.Add("geom").Set("name", "box_geom").Set("type", "box").Set("size", {0.1, 0.1, 0.1});
  scene.worldbody().Add("geom").Set("name", "floor").Set("type", "plane").Set("size", "1 1 0.1");
  World world = World::FromXmlString(scene.ToXml());
  EXPECT_GE(world.GeomId("box_geom"), 0);
  EXPECT_THAT(scene.ToXml(), HasSubstr("<freejoint/>"));
}

}  // namespace
}  // namespace graspose::sim
