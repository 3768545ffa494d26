#include "graspose/rigid/object/object.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "graspose/io/atomic_file.h"
#include "support/common/error_messages.h"
#include "support/common/temp_dir.h"

namespace graspose::rigid {
namespace {

using graspose::testing::MessageOf;
using ::testing::HasSubstr;

// Round trips are exact: JSON numbers are written with the shortest text that reads back.
constexpr double kExact = 0.0;
// Arithmetic of one rotation and a few additions: a few ulps of metres.
constexpr double kArithmeticTolerance = 1e-12;

ObjectConfig Drill() {
  ObjectConfig object;
  object.name = "drill";
  object.obj_id = 3;
  object.dimensions_m = Eigen::Vector3d(0.06, 0.18, 0.20);
  GraspSpec grasp;
  grasp.name = "handle";
  grasp.p_OG = Eigen::Vector3d(0, -0.05, 0.08);
  grasp.approach_O = Eigen::Vector3d(1, 0, 0);
  grasp.pregrasp_distance_m = 0.1;
  object.grasps.push_back(grasp);
  return object;
}

std::string ErrorOf(const nlohmann::json& json) {
  try {
    ObjectConfigFromJson(json, "obj.json");
  } catch (const std::invalid_argument& error) {
    return error.what();
  }
  return "";
}

TEST(Object, BoxSitsOnTheContactPoint) {
  const geometry::Box3 box = Drill().Box();
  EXPECT_EQ(box.min_O, Eigen::Vector3d(-0.03, -0.09, 0.0));
  EXPECT_EQ(box.max_O, Eigen::Vector3d(0.03, 0.09, 0.20));
  EXPECT_NEAR(Drill().BoxDiameter(), std::sqrt(0.06 * 0.06 + 0.18 * 0.18 + 0.2 * 0.2),
              kArithmeticTolerance);
}

TEST(Object, BopModelKeepsItsCentredBoxAndSymmetry) {
  // LINEMOD's eggbox (models_info.json, mm): origin at the model's centre, a symmetry.
  io::BopObjectInfo model;
  model.obj_id = 10;
  model.diameter_m = 0.164628;
  model.min_m = Eigen::Vector3d(-0.0751, -0.0535, -0.0348);
  model.size_m = Eigen::Vector3d(0.1502, 0.1070, 0.0696);
  model.symmetries_discrete.push_back(geometry::RigidTransform(
      Eigen::Matrix3d(Eigen::Vector3d(-1, -1, 1).asDiagonal()), Eigen::Vector3d::Zero()));
  const ObjectConfig object = ObjectFromBopModel(model, "eggbox", std::nullopt);
  EXPECT_EQ(object.obj_id, 10);
  EXPECT_TRUE(object.symmetric);
  EXPECT_FALSE(object.mesh.has_value());
  EXPECT_NEAR((object.Box().min_O - model.min_m).norm(), 0.0, kArithmeticTolerance);
  EXPECT_NEAR((object.Box().Size() - model.size_m).norm(), 0.0, kArithmeticTolerance);
  // The box's corner round-trips through the file.
  const ObjectConfig back = ObjectConfigFromJson(ToJson(object), "eggbox.json");
  ASSERT_TRUE(back.box_min_m.has_value());
  EXPECT_EQ(*back.box_min_m, *object.box_min_m);
  // With a mesh, BOP's millimetres.
  EXPECT_DOUBLE_EQ(ObjectFromBopModel(model, "eggbox", "obj_000010.ply").mesh_scale_to_m, 1e-3);
  // A flat model has no 3D box; obj_id 0 is not an object file's id.
  model.size_m.z() = 0;
  EXPECT_THAT(
      MessageOf<std::invalid_argument>([&] { ObjectFromBopModel(model, "eggbox", std::nullopt); }),
      HasSubstr("has a zero side"));
  model.size_m.z() = 0.07;
  model.obj_id = 0;
  EXPECT_THAT(
      MessageOf<std::invalid_argument>([&] { ObjectFromBopModel(model, "eggbox", std::nullopt); }),
      HasSubstr("obj_id (0)"));
  nlohmann::json json = ToJson(object);
  json["box_min_m"] = {0.0, 0.0, 20.0};
  EXPECT_THAT(ErrorOf(json), HasSubstr("box_min_m"));
}

TEST(Object, JsonRoundTrip) {
  const ObjectConfig object = Drill();
  const ObjectConfig back = ObjectConfigFromJson(ToJson(object), "test");
  EXPECT_EQ(back.name, object.name);
  EXPECT_EQ(back.obj_id, object.obj_id);
  EXPECT_NEAR((back.dimensions_m - object.dimensions_m).norm(), 0, kExact);
  ASSERT_EQ(back.grasps.size(), 1u);
  EXPECT_EQ(back.grasps[0].p_OG, object.grasps[0].p_OG);
  EXPECT_EQ(back.grasps[0].approach_O, object.grasps[0].approach_O);
}

TEST(Object, MinimalFileNeedsOnlyNameAndDimensions) {
  const ObjectConfig object = ObjectConfigFromJson(
      nlohmann::json::parse(R"({"name": "cup", "dimensions_m": [0.08, 0.08, 0.1]})"), "cup.json");
  EXPECT_EQ(object.obj_id, 1);
  EXPECT_FALSE(object.mesh.has_value());
  EXPECT_TRUE(object.grasps.empty());
}

TEST(Object, ApproachIsNormalised) {
  nlohmann::json json = ToJson(Drill());
  json["grasps"][0]["approach"] = {0, 0, -5};
  const ObjectConfig object = ObjectConfigFromJson(json, "test");
  EXPECT_EQ(object.grasps[0].approach_O, Eigen::Vector3d(0, 0, -1));
}

TEST(Object, BadContentNamesFieldAndValue) {
  nlohmann::json json = ToJson(Drill());
  json.erase("dimensions_m");
  EXPECT_THAT(ErrorOf(json), HasSubstr("missing required field \"dimensions_m\""));

  json = ToJson(Drill());
  json["dimensions_m"] = {0.06, -0.18, 0.2};
  EXPECT_THAT(ErrorOf(json), HasSubstr("dimensions_m"));
  EXPECT_THAT(ErrorOf(json), HasSubstr("-0.18"));

  json = ToJson(Drill());
  json["dimensions_m"] = {60, 180, 200};  // millimetres by mistake
  EXPECT_THAT(ErrorOf(json), HasSubstr("metres"));

  json = ToJson(Drill());
  json["colour"] = "red";
  EXPECT_THAT(ErrorOf(json), HasSubstr("unknown field \"colour\""));

  json = ToJson(Drill());
  json["grasps"][0]["approach"] = {0, 0, 0};
  EXPECT_THAT(ErrorOf(json), HasSubstr("grasps[0].approach"));

  json = ToJson(Drill());
  json["name"] = "my drill";
  EXPECT_THAT(ErrorOf(json), HasSubstr("\"my drill\""));
}

TEST(Object, FileResolvesMeshNextToIt) {
  testing::TempDir dir;
  io::WriteFileAtomically(dir / "models/drill.ply", "ply\n");
  ObjectConfig object = Drill();
  object.mesh = "drill.ply";
  WriteObjectFile(dir / "models/drill.json", object);
  const ObjectConfig back = ReadObjectFile(dir / "models/drill.json");
  ASSERT_TRUE(back.mesh.has_value());
  EXPECT_EQ(*back.mesh, dir / "models/drill.ply");

  object.mesh = "missing.ply";
  WriteObjectFile(dir / "models/other.json", object);
  try {
    ReadObjectFile(dir / "models/other.json");
    FAIL();
  } catch (const std::invalid_argument& error) {
    EXPECT_THAT(error.what(), HasSubstr("other.json"));
    EXPECT_THAT(error.what(), HasSubstr("missing.ply"));
  }
}

TEST(Object, GraspPosesFollowTheObjectPose) {
  // Object turned 90 deg about the camera's z and 1 m in front of it.
  Eigen::Matrix3d R_CO;
  R_CO << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  const geometry::RigidTransform X_CO(R_CO, Eigen::Vector3d(0, 0, 1));
  const std::vector<GraspPose> grasps = GraspPosesInFrame(Drill(), X_CO);
  ASSERT_EQ(grasps.size(), 1u);
  // p_OG = (0, -0.05, 0.08) -> R * p = (0.05, 0, 0.08), plus (0, 0, 1).
  EXPECT_NEAR((grasps[0].p_CG - Eigen::Vector3d(0.05, 0, 1.08)).norm(), 0, kArithmeticTolerance);
  EXPECT_NEAR((grasps[0].approach_C - Eigen::Vector3d(0, 1, 0)).norm(), 0, kArithmeticTolerance);
  // The pre-grasp point is 10 cm back along the approach.
  EXPECT_NEAR((grasps[0].p_CPregrasp - Eigen::Vector3d(0.05, -0.1, 1.08)).norm(), 0,
              kArithmeticTolerance);
}

}  // namespace
}  // namespace graspose::rigid
