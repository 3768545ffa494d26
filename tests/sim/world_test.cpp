#include "graspose/sim/world.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "graspose/core/math.h"
#include "graspose/core/random.h"
#include "support/common/temp_dir.h"

namespace graspose::sim {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::Not;

using core::kPi;
// Poses read back from MuJoCo go through its double-precision kinematics only.
constexpr double kPoseTolerance = 1e-12;

// Expects `statement` to throw E whose what() matches `matcher`.
template <typename E, typename F, typename M>
void ExpectThrowWithMessage(F&& statement, const M& matcher) {
  try {
    statement();
    ADD_FAILURE() << "expected an exception";
  } catch (const E& error) {
    EXPECT_THAT(error.what(), matcher);
  }
}

constexpr const char* kFallingBoxXml = R"(
<mujoco>
  <option timestep="0.002"/>
  <worldbody>
    <geom name="floor" type="plane" size="1 1 0.1"/>
    <body name="box" pos="0 0 1">
      <freejoint name="box_free"/>
      <geom name="box_geom" type="box" size="0.05 0.05 0.05" mass="1"/>
    </body>
    <body name="arm" pos="0.5 0 0.2" quat="0.5 0.5 0.5 0.5">
      <joint name="shoulder" type="hinge" axis="0 0 1"/>
      <geom name="arm_geom" type="capsule" fromto="0 0 0 0.3 0 0" size="0.02"/>
      <body name="hand" pos="0.3 0 0">
        <joint name="slider" type="slide" axis="1 0 0"/>
        <geom name="hand_geom" type="sphere" size="0.03"/>
      </body>
    </body>
    <body name="target" mocap="true" pos="-0.5 0 0.5">
      <geom name="target_geom" type="sphere" size="0.02" contype="0" conaffinity="0"/>
    </body>
  </worldbody>
  <actuator>
    <position name="shoulder_servo" joint="shoulder" kp="50"/>
  </actuator>
</mujoco>)";

TEST(World, LoadsMjcfFromStringWithNamedObjects) {
  const World world = World::FromXmlString(kFallingBoxXml);
  EXPECT_EQ(world.body_count(), 5);  // world, box, arm, hand, target
  EXPECT_EQ(world.geom_count(), 5);
  EXPECT_EQ(world.BodyName(0), "world");
  EXPECT_EQ(world.BodyName(world.BodyId("hand")), "hand");
  EXPECT_EQ(world.GeomName(world.GeomId("box_geom")), "box_geom");
  EXPECT_EQ(world.GeomBodyId(world.GeomId("box_geom")), world.BodyId("box"));
  EXPECT_EQ(world.source_name(), "model.xml");
  EXPECT_DOUBLE_EQ(world.time_s(), 0.0);
  EXPECT_DOUBLE_EQ(world.timestep_s(), 0.002);
  EXPECT_EQ(world.warning_count(), 0);
}

TEST(World, XmlErrorNamesTheSourceAndQuotesMujoco) {
  WorldOptions options;
  options.source_name = "scene.xml";
  ExpectThrowWithMessage<std::invalid_argument>(
      [&] {
        World::FromXmlString("<mujoco>\n<worldbody>\n<bogus/>\n</worldbody>\n</mujoco>", options);
      },
      AllOf(HasSubstr("MJCF \"scene.xml\": XML Error"), HasSubstr("unrecognized element"),
            HasSubstr("'bogus', line 3"), Not(HasSubstr("\n"))));
}

TEST(World, MalformedXmlIsAnInvalidArgument) {
  ExpectThrowWithMessage<std::invalid_argument>([] { World::FromXmlString("<mujoco><worldbody>"); },
                                                HasSubstr("MJCF \"model.xml\": "));
}

TEST(World, CompileErrorNamesTheSourceAndTheProblem) {
  ExpectThrowWithMessage<std::invalid_argument>(
      [] {
        World::FromXmlString(
            "<mujoco><worldbody><geom type=\"box\" size=\"0.1 0.1 0.1\" material=\"nowhere\"/>"
            "</worldbody></mujoco>");
      },
      AllOf(HasSubstr("MJCF \"model.xml\": "), HasSubstr("nowhere")));
}

TEST(World, FileErrorNamesThePath) {
  testing::TempDir dir;
  const std::filesystem::path path = dir / "broken_scene.xml";
  std::ofstream(path) << "<mujoco><worldbody><geom type=\"box\" size=\"x\"/></worldbody></mujoco>";
  ExpectThrowWithMessage<std::invalid_argument>(
      [&] { World::FromXmlFile(path); },
      AllOf(HasSubstr("MJCF \"" + path.string() + "\": "), HasSubstr("Error")));
}

TEST(World, MissingFileNamesThePath) {
  testing::TempDir dir;
  ExpectThrowWithMessage<std::invalid_argument>(
      [&] { World::FromXmlFile(dir / "absent.xml"); },
      AllOf(HasSubstr("absent.xml"), HasSubstr("no such file")));
}

TEST(World, LoadsFileWithAssetsBesideIt) {
  testing::TempDir dir;
  cv::Mat image(8, 8, CV_8UC3, cv::Scalar(0, 0, 255));
  ASSERT_TRUE(cv::imwrite((dir / "red.png").string(), image));
  std::ofstream(dir / "scene.xml")
      << "<mujoco><asset><texture name=\"red\" type=\"2d\" file=\"red.png\"/></asset>"
         "<worldbody><body name=\"b\"/></worldbody></mujoco>";
  const World world = World::FromXmlFile(dir / "scene.xml");
  EXPECT_EQ(world.source_name(), (dir / "scene.xml").string());
  EXPECT_EQ(world.BodyId("b"), 1);
}

TEST(World, StringModelResolvesDiskAssetsAgainstBaseDir) {
  testing::TempDir dir;
  ASSERT_TRUE(cv::imwrite((dir / "red.png").string(), cv::Mat(8, 8, CV_8UC3, cv::Scalar::all(9))));
  const std::string xml =
      "<mujoco><asset><texture name=\"red\" type=\"2d\" file=\"red.png\"/></asset>"
      "<worldbody/></mujoco>";
  WorldOptions options;
  options.base_dir = dir.path();
  EXPECT_NO_THROW(World::FromXmlString(xml, options));
  options.base_dir = dir / "elsewhere";
  ExpectThrowWithMessage<std::invalid_argument>(
      [&] { World::FromXmlString(xml, options); },
      AllOf(HasSubstr("PNG file load error"), HasSubstr("name = red"),
            HasSubstr("read relative to \"" + (dir / "elsewhere").string() + "\"")));
}

// A binary STL (80-byte header, count, 50 bytes per facet) of the tetrahedron with corners at
// the origin and the three unit points scaled by `size`.
std::vector<unsigned char> TetrahedronStl(float size) {
  const float p[4][3] = {{0, 0, 0}, {size, 0, 0}, {0, size, 0}, {0, 0, size}};
  const int faces[4][3] = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  std::vector<unsigned char> bytes(80, 0);
  const uint32_t count = 4;
  auto append = [&bytes](const void* data, size_t size_bytes) {
    const auto* begin = static_cast<const unsigned char*>(data);
    bytes.insert(bytes.end(), begin, begin + size_bytes);
  };
  append(&count, sizeof(count));
  for (const auto& face : faces) {
    const float normal[3] = {0, 0, 0};  // MuJoCo recomputes normals
    append(normal, sizeof(normal));
    for (int corner : face) append(p[corner], sizeof(p[corner]));
    const uint16_t attributes = 0;
    append(&attributes, sizeof(attributes));
  }
  return bytes;
}

TEST(World, ServesMeshesImagesAndIncludesFromMemory) {
  WorldOptions options;
  options.files["tetra.stl"] = TetrahedronStl(0.1f);
  options.images["board.png"] = cv::Mat(16, 32, CV_8UC3, cv::Scalar(10, 20, 30));
  const std::string part = "<mujoco><worldbody><body name=\"included\"/></worldbody></mujoco>";
  options.files["part.xml"] = std::vector<unsigned char>(part.begin(), part.end());
  // The folder in the reference is dropped: MuJoCo matches the file name.
  const World world = World::FromXmlString(R"(
    <mujoco>
      <asset>
        <mesh name="tetra" file="meshes/tetra.stl"/>
        <texture name="board" type="2d" file="board.png"/>
        <material name="board" texture="board"/>
      </asset>
      <worldbody>
        <geom name="tetra_geom" type="mesh" mesh="tetra"/>
        <geom name="board_geom" type="plane" size="0.1 0.1 0.01" material="board"/>
      </worldbody>
      <include file="part.xml"/>
    </mujoco>)",
                                           options);
  EXPECT_EQ(world.geom_count(), 2);
  EXPECT_GE(world.GeomId("tetra_geom"), 0);
  EXPECT_GE(world.BodyId("included"), 1);
}

TEST(WorldOptions, ValidateRejectsBadEntries) {
  const auto expect_rejected = [](const WorldOptions& options, const std::string& fragment) {
    ExpectThrowWithMessage<std::invalid_argument>([&] { options.ValidateOrThrow(); },
                                                  HasSubstr(fragment));
  };
  WorldOptions options;
  EXPECT_NO_THROW(options.ValidateOrThrow());
  options.source_name = "";
  expect_rejected(options, "source_name");

  options = WorldOptions();
  options.files["meshes/a.stl"] = {1, 2, 3};
  expect_rejected(options, "\"meshes/a.stl\"");

  options = WorldOptions();
  options.files[kReservedModelFileName] = {1};
  expect_rejected(options, "reserved");

  options = WorldOptions();
  options.images["board.jpg"] = cv::Mat(4, 4, CV_8UC3);
  expect_rejected(options, "\"board.jpg\" must end in \".png\"");

  options = WorldOptions();
  options.images["board.png"] = cv::Mat(4, 4, CV_32FC1);
  expect_rejected(options, "\"board.png\" has OpenCV type");

  options = WorldOptions();
  options.images["board.png"] = cv::Mat();
  expect_rejected(options, "is empty");

  options = WorldOptions();
  options.images["board.png"] = cv::Mat(4, 4, CV_8UC1);
  options.files["board.png"] = {1};
  expect_rejected(options, "both in files and images");
}

TEST(World, UnknownNamesAreNamedWithSomeThatExist) {
  const World world = World::FromXmlString(kFallingBoxXml);
  ExpectThrowWithMessage<std::invalid_argument>(
      [&] { world.BodyId("bxo"); },
      AllOf(HasSubstr("unknown body \"bxo\" in MJCF \"model.xml\""), HasSubstr("5 bodies"),
            HasSubstr("\"world\""), HasSubstr("\"box\""), HasSubstr("\"hand\"")));
  ExpectThrowWithMessage<std::invalid_argument>([&] { world.X_WB("nope"); },
                                                HasSubstr("unknown body \"nope\""));
  ExpectThrowWithMessage<std::invalid_argument>(
      [&] { world.GeomId("box"); },
      AllOf(HasSubstr("unknown geom \"box\""), HasSubstr("\"box_geom\"")));
  ExpectThrowWithMessage<std::invalid_argument>(
      [&] { world.JointId("elbow"); },
      AllOf(HasSubstr("unknown joint \"elbow\""), HasSubstr("\"shoulder\"")));
  ExpectThrowWithMessage<std::invalid_argument>([&] { world.ActuatorId("grip"); },
                                                HasSubstr("unknown actuator \"grip\""));
  ExpectThrowWithMessage<std::invalid_argument>([&] { world.X_WCamera("eye"); },
                                                HasSubstr("unknown camera \"eye\""));
  ExpectThrowWithMessage<std::invalid_argument>([&] { world.X_WB(99); }, HasSubstr("body id (99)"));
  ExpectThrowWithMessage<std::invalid_argument>([&] { world.GeomName(-1); },
                                                HasSubstr("geom id (-1)"));
}

TEST(World, ListsOnlyAFewNamesOfALargeModel) {
  std::string xml = "<mujoco><worldbody>";
  for (int i = 0; i < 40; ++i) xml += "<body name=\"link" + std::to_string(i) + "\"/>";
  xml += "</worldbody></mujoco>";
  const World world = World::FromXmlString(xml);
  ExpectThrowWithMessage<std::invalid_argument>(
      [&] { world.BodyId("link99"); }, AllOf(HasSubstr("41 bodies"), HasSubstr("\"link0\""),
                                             HasSubstr(", ...)"), Not(HasSubstr("\"link30\""))));
}

TEST(World, BodyPoseFollowsMjcfQuaternionOrderWxyz) {
  // (w, x, y, z) = (0.5, 0.5, 0.5, 0.5) is a 120 deg turn about (1, 1, 1) that maps x to y,
  // y to z and z to x; read as (x, y, z, w) it would be the same by symmetry, so a second,
  // asymmetric rotation is checked below.
  const World world = World::FromXmlString(kFallingBoxXml);
  const geometry::RigidTransform X_WArm = world.X_WB("arm");
  Eigen::Matrix3d expected;
  expected << 0, 0, 1, 1, 0, 0, 0, 1, 0;
  EXPECT_TRUE(X_WArm.rotation().isApprox(expected, kPoseTolerance)) << X_WArm;
  EXPECT_TRUE(X_WArm.translation().isApprox(Eigen::Vector3d(0.5, 0, 0.2), kPoseTolerance));

  // A 90 deg turn about z: (w, x, y, z) = (cos 45, 0, 0, sin 45).
  const World turned = World::FromXmlString(
      "<mujoco><worldbody><body name=\"b\" pos=\"1 2 3\" quat=\"0.7071067811865476 0 0 "
      "0.7071067811865476\"><body name=\"c\" pos=\"1 0 0\"/></body></worldbody></mujoco>");
  Eigen::Matrix3d Rz;
  Rz << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  EXPECT_TRUE(turned.X_WB("b").rotation().isApprox(Rz, kPoseTolerance)) << turned.X_WB("b");
  // A child's pose composes with its parent's: p_WC = X_WB * p_BC.
  EXPECT_TRUE(turned.X_WB("c").translation().isApprox(Eigen::Vector3d(1, 3, 3), kPoseTolerance))
      << turned.X_WB("c");
}

TEST(World, GeomPoseIsTheGeomsOwnFrame) {
  const World world = World::FromXmlString(
      "<mujoco><worldbody><body name=\"b\" pos=\"0 0 1\"><geom name=\"g\" type=\"box\" "
      "pos=\"0.1 0 0\" euler=\"0 0 90\" size=\"0.1 0.2 0.3\"/></body></worldbody></mujoco>");
  const geometry::RigidTransform X_WG = world.X_WGeom("g");
  EXPECT_TRUE(X_WG.translation().isApprox(Eigen::Vector3d(0.1, 0, 1), kPoseTolerance));
  EXPECT_NEAR((X_WG.rotation() * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), 0,
              1e-9);
}

TEST(World, SteppingMakesAFreeBodyFall) {
  World world = World::FromXmlString(kFallingBoxXml);
  const double z0 = world.X_WB("box").translation().z();
  const int steps = 100;
  world.Step(steps);
  const double t = steps * world.timestep_s();
  EXPECT_NEAR(world.time_s(), t, 1e-12);
  // Free fall z0 - g t^2 / 2; MuJoCo's semi-implicit Euler is off by g t dt / 2 (2 mm here).
  const double kIntegrationTolerance = 9.81 * t * world.timestep_s();
  EXPECT_NEAR(world.X_WB("box").translation().z(), z0 - 0.5 * 9.81 * t * t, kIntegrationTolerance);
  world.Step(0);
  EXPECT_NEAR(world.time_s(), t, 1e-12);
  EXPECT_THROW(world.Step(-1), std::invalid_argument);
  EXPECT_EQ(world.warning_count(), 0);
}

TEST(World, ResetRestoresTheInitialState) {
  World world = World::FromXmlString(kFallingBoxXml);
  const geometry::RigidTransform X_WB0 = world.X_WB("box");
  world.Step(50);
  world.Reset();
  EXPECT_DOUBLE_EQ(world.time_s(), 0.0);
  EXPECT_TRUE(world.X_WB("box").IsNearlyEqualTo(X_WB0, kPoseTolerance, kPoseTolerance));
}

TEST(World, SetBodyPoseMovesFreeAndMocapBodiesAtOnce) {
  World world = World::FromXmlString(kFallingBoxXml);
  core::Rng rng(7);
  for (int sample = 0; sample < 20; ++sample) {
    const geometry::RigidTransform X_WB = geometry::RigidTransform::FromRvecTvec(
        Eigen::Vector3d(rng.Uniform(-2, 2), rng.Uniform(-2, 2), rng.Uniform(-2, 2)),
        Eigen::Vector3d(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(0.5, 2)));
    world.SetBodyPose("box", X_WB);
    EXPECT_TRUE(world.X_WB("box").IsNearlyEqualTo(X_WB, 1e-9, 1e-12)) << X_WB;
    // The geom sits at the body's origin, so its pose moved too.
    EXPECT_TRUE(world.X_WGeom("box_geom").IsNearlyEqualTo(X_WB, 1e-9, 1e-12));
    world.SetBodyPose("target", X_WB);
    EXPECT_TRUE(world.X_WB("target").IsNearlyEqualTo(X_WB, 1e-9, 1e-12)) << X_WB;
  }
  // The velocity is zeroed: one step from rest moves the body by about g dt^2 only.
  const geometry::RigidTransform X_rest =
      geometry::RigidTransform::FromRvecTvec(Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 1));
  world.Step(10);
  world.SetBodyPose("box", X_rest);
  world.Step(1);
  EXPECT_NEAR(world.X_WB("box").translation().z(), 1.0, 1e-4);
  ExpectThrowWithMessage<std::invalid_argument>(
      [&] { world.SetBodyPose("arm", X_rest); },
      AllOf(HasSubstr("\"arm\""), HasSubstr("neither a mocap body nor")));
}

TEST(World, JointPositionsMoveChildBodies) {
  World world = World::FromXmlString(kFallingBoxXml);
  const Eigen::Vector3d p_WHand0 = world.X_WB("hand").translation();
  world.SetJointPosition("shoulder", 0.5 * kPi);
  EXPECT_DOUBLE_EQ(world.JointPosition("shoulder"), 0.5 * kPi);
  // The arm's z axis is the world's x (see BodyPoseFollowsMjcfQuaternionOrderWxyz); a quarter
  // turn about it swings the 0.3 m arm from the world's +y to +z.
  const Eigen::Vector3d p_WHand = world.X_WB("hand").translation();
  EXPECT_TRUE((p_WHand - p_WHand0).isApprox(Eigen::Vector3d(0, -0.3, 0.3), 1e-9))
      << (p_WHand - p_WHand0).transpose();
  world.SetJointPosition("slider", 0.1);
  EXPECT_DOUBLE_EQ(world.JointPosition("slider"), 0.1);
  EXPECT_THROW(world.SetJointPosition("box_free", 0.0), std::invalid_argument);
  EXPECT_THROW(world.JointPosition("box_free"), std::invalid_argument);
  EXPECT_THROW(world.SetJointPosition("shoulder", std::nan("")), std::invalid_argument);
}

TEST(World, ControlDrivesAPositionServo) {
  World world = World::FromXmlString(R"(
    <mujoco>
      <option gravity="0 0 0"/>
      <worldbody>
        <body name="link">
          <joint name="hinge" type="hinge" axis="0 0 1" damping="2"/>
          <geom type="box" size="0.1 0.02 0.02" pos="0.1 0 0" mass="0.5"/>
        </body>
      </worldbody>
      <actuator><position name="servo" joint="hinge" kp="20"/></actuator>
    </mujoco>)");
  world.SetControl("servo", 0.3);
  world.Step(1000);
  // Without gravity the servo's only steady state is its target; after 2 s (a time constant
  // of damping / kp = 0.1 s, 20 of them) the remaining error is far below 1e-3 rad.
  EXPECT_NEAR(world.JointPosition("hinge"), 0.3, 1e-3);
  EXPECT_THROW(world.SetControl("servo", INFINITY), std::invalid_argument);
  EXPECT_THROW(world.SetControl("motor", 1.0), std::invalid_argument);
}

TEST(World, BodyPositionsReadsManyBodiesAtOnce) {
  const World world = World::FromXmlString(kFallingBoxXml);
  const std::vector<int> ids = {world.BodyId("box"), world.BodyId("target"), 0};
  const Eigen::Matrix3Xd positions = world.BodyPositions(ids);
  ASSERT_EQ(positions.cols(), 3);
  EXPECT_TRUE(positions.col(0).isApprox(Eigen::Vector3d(0, 0, 1)));
  EXPECT_TRUE(positions.col(1).isApprox(Eigen::Vector3d(-0.5, 0, 0.5)));
  EXPECT_TRUE(positions.col(2).isZero());
  EXPECT_THROW(world.BodyPositions({1, 77}), std::invalid_argument);
}

TEST(World, SetGeomRgbaChecksItsRange) {
  World world = World::FromXmlString(kFallingBoxXml);
  EXPECT_NO_THROW(world.SetGeomRgba("box_geom", Eigen::Vector4d(1, 0, 0, 1)));
  ExpectThrowWithMessage<std::invalid_argument>(
      [&] { world.SetGeomRgba("box_geom", Eigen::Vector4d(1.5, 0, 0, 1)); },
      AllOf(HasSubstr("\"box_geom\""), HasSubstr("[0, 1]")));
}

TEST(World, CameraPoseIsInOpenCvConvention) {
  // An MJCF camera at (0, 0, 2) with default orientation looks down the world's -z with the
  // world's +y up in its image.
  const World world = World::FromXmlString(
      "<mujoco><worldbody><camera name=\"top\" pos=\"0 0 2\" fovy=\"60\"/></worldbody>"
      "</mujoco>");
  const geometry::RigidTransform X_WC = world.X_WCamera("top");
  EXPECT_TRUE((X_WC.rotation().col(2) - Eigen::Vector3d(0, 0, -1)).isZero(1e-12));  // forward
  EXPECT_TRUE((X_WC.rotation().col(1) - Eigen::Vector3d(0, -1, 0)).isZero(1e-12));  // down
  EXPECT_TRUE((X_WC.rotation().col(0) - Eigen::Vector3d(1, 0, 0)).isZero(1e-12));   // right
  EXPECT_TRUE(X_WC.translation().isApprox(Eigen::Vector3d(0, 0, 2)));
  EXPECT_DOUBLE_EQ(world.CameraFovYDeg("top"), 60.0);
}

TEST(World, ClipDistancesFollowTheModelExtent) {
  const World world = World::FromXmlString(
      "<mujoco><visual><map znear=\"0.02\" zfar=\"40\"/></visual><statistic extent=\"2\"/>"
      "<worldbody/></mujoco>");
  EXPECT_NEAR(world.default_near_m(), 0.04, 1e-7);  // float in mjVisual
  EXPECT_NEAR(world.default_far_m(), 80.0, 1e-5);
}

// Three boxes resting on a floor need more than the two contacts the model allows.
constexpr const char* kContactOverflowXml = R"(
<mujoco>
  <size nconmax="2"/>
  <worldbody>
    <geom type="plane" size="1 1 0.1"/>
    <body pos="0 0 0.05"><freejoint/><geom type="box" size="0.05 0.05 0.05"/></body>
    <body pos="0.3 0 0.05"><freejoint/><geom type="box" size="0.05 0.05 0.05"/></body>
    <body pos="-0.3 0 0.05"><freejoint/><geom type="box" size="0.05 0.05 0.05"/></body>
  </worldbody>
</mujoco>)";

TEST(World, WarningsAreCountedEveryTime) {
  World world = World::FromXmlString(kContactOverflowXml);
  world.Step(10);
  // MuJoCo prints the contact-buffer warning once but it happens at every step (the load's
  // mj_forward and 10 steps at least).
  EXPECT_GE(world.warning_count(), 10);
  ASSERT_FALSE(world.recent_warnings().empty());
  EXPECT_THAT(world.recent_warnings().front(), HasSubstr("nconmax"));
  const int64_t before = world.warning_count();
  world.Step(5);
  EXPECT_GE(world.warning_count(), before + 5);
  EXPECT_LE(world.recent_warnings().size(), 32u);
  // After a reset MuJoCo's counters restart; ours keeps counting up.
  world.Reset();
  world.Step(3);
  EXPECT_GE(world.warning_count(), before + 8);
}

TEST(World, MujocoErrorsBecomeExceptions) {
  // A 200-entry stack cannot hold one contact's solver data: MuJoCo calls its error handler,
  // which by default would exit the process.
  ExpectThrowWithMessage<std::runtime_error>(
      [] {
        World world = World::FromXmlString(R"(
          <mujoco>
            <size nstack="200"/>
            <worldbody>
              <geom type="plane" size="1 1 0.1"/>
              <body pos="0 0 0.05"><freejoint/><geom type="box" size="0.05 0.05 0.05"/></body>
            </worldbody>
          </mujoco>)");
        world.Step(10);
      },
      HasSubstr("MuJoCo error: Stack overflow"));
  // The process carries on and loads the next model.
  EXPECT_NO_THROW(World::FromXmlString(kFallingBoxXml));
}

TEST(World, MovedWorldKeepsItsState) {
  World world = World::FromXmlString(kFallingBoxXml);
  world.Step(10);
  const uint64_t id = world.unique_id();
  World moved = std::move(world);
  EXPECT_EQ(moved.unique_id(), id);
  EXPECT_NEAR(moved.time_s(), 10 * moved.timestep_s(), 1e-12);
  World other = World::FromXmlString(kFallingBoxXml);
  EXPECT_NE(other.unique_id(), id);
  other = std::move(moved);
  EXPECT_EQ(other.unique_id(), id);
}

// Two equal 1 kg sliders joined by a spring on q_a - q_b (World::SetJointSprings): they meet in
// the middle, their centre of mass still (no other force), and bad springs name the problem.
TEST(World, JointSpringsPullJointsTogetherAndCheckTheirInput) {
  World world = World::FromXmlString(R"(
    <mujoco>
      <option gravity="0 0 0" timestep="0.002"/>
      <worldbody>
        <body name="a"><joint name="ja" type="slide" axis="1 0 0"/>
          <geom type="sphere" size="0.05" mass="1" contype="0" conaffinity="0"/></body>
        <body name="b" pos="0 1 0"><joint name="jb" type="slide" axis="1 0 0"/>
          <geom type="sphere" size="0.05" mass="1" contype="0" conaffinity="0"/></body>
        <body name="f" pos="0 2 0"><freejoint name="jf"/>
          <geom type="sphere" size="0.05" mass="1" contype="0" conaffinity="0"/></body>
      </worldbody>
    </mujoco>)");
  const int a = world.JointId("ja"), b = world.JointId("jb");
  JointSpring spring;
  spring.joints = {{a, 1.0}, {b, -1.0}};
  spring.stiffness = 50.0;
  spring.damping = 5.0;
  world.SetJointSprings({spring});
  world.SetJointPosition("ja", 0.1);
  world.Step(1000);  // 2 s: the damped spring (time constant 0.4 s) has settled
  EXPECT_NEAR(world.JointPosition("ja"), 0.05, 1e-4);
  EXPECT_NEAR(world.JointPosition("jb"), 0.05, 1e-4);
  // No springs: nothing pulls any more.
  world.SetJointSprings({});
  world.SetJointPosition("ja", 0.2);
  world.Step(100);
  EXPECT_DOUBLE_EQ(world.JointPosition("ja"), 0.2);

  JointSpring bad = spring;
  bad.joints = {};
  ExpectThrowWithMessage<std::invalid_argument>(
      [&] {
        world.SetJointSprings({spring, bad});
      },
      HasSubstr("spring 1 has no joints"));
  bad.joints = {{7, 1.0}};
  ExpectThrowWithMessage<std::invalid_argument>([&] { world.SetJointSprings({bad}); },
                                                HasSubstr("joint id 7, not in [0, 3)"));
  bad.joints = {{world.JointId("jf"), 1.0}};
  ExpectThrowWithMessage<std::invalid_argument>([&] { world.SetJointSprings({bad}); },
                                                HasSubstr("is a ball or free joint"));
  bad.joints = {{a, std::nan("")}};
  ExpectThrowWithMessage<std::invalid_argument>([&] { world.SetJointSprings({bad}); },
                                                HasSubstr("must be finite"));
  bad.joints = {{a, 1.0}};
  bad.stiffness = -1.0;
  ExpectThrowWithMessage<std::invalid_argument>([&] { world.SetJointSprings({bad}); },
                                                HasSubstr("stiffness -1"));
}

}  // namespace
}  // namespace graspose::sim
