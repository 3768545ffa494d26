// The simulated objects (sim_objects.h): built-in shapes with tight centred boxes, their
// configs and BOP model info, and meshes checked to be in the object frame.
#include "graspose/rigid/sim/sim_objects.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <string>
#include <vector>

#include "graspose/core/math.h"
#include "graspose/io/bop_dataset.h"
#include "graspose/io/ply.h"
#include "support/common/temp_dir.h"
#include "support/rigid/sim_meshes.h"

namespace graspose::rigid {
namespace {

using ::testing::HasSubstr;
using testing::WedgeMesh;

// Built-in geoms are placed to touch every face of their box exactly: only rounding remains.
constexpr double kDesignTolerance_m = 1e-12;

TEST(SimObjects, BuiltinsHaveTightCentredBoxesAndRealisticSizes) {
  // Nominal sizes (W, L, H) from the issue; the built-ins stay within 30% of each.
  const std::map<std::string, Eigen::Vector3d> nominal = {
      {"drill", {0.06, 0.18, 0.20}}, {"pliers", {0.06, 0.20, 0.02}}, {"tool", {0.03, 0.03, 0.20}}};
  std::set<int> ids;
  for (const std::string& name : BuiltinObjectNames()) {
    SCOPED_TRACE(name);
    const SimObject object = BuiltinSimObject(name);
    EXPECT_EQ(object.config.name, name);
    EXPECT_NO_THROW(object.config.ValidateOrThrow());
    EXPECT_FALSE(object.mesh.has_value());
    EXPECT_GE(object.geoms.size(), 3u);
    EXPECT_GE(object.config.grasps.size(), 1u);
    ids.insert(object.config.obj_id);
    const geometry::Box3 bounds = SimObjectBounds(object);
    const geometry::Box3 box = object.config.Box();
    EXPECT_LT((bounds.min_O - box.min_O).cwiseAbs().maxCoeff(), kDesignTolerance_m);
    EXPECT_LT((bounds.max_O - box.max_O).cwiseAbs().maxCoeff(), kDesignTolerance_m);
    const Eigen::Vector3d ratio = object.config.dimensions_m.cwiseQuotient(nominal.at(name));
    EXPECT_GT(ratio.minCoeff(), 0.7) << object.config.dimensions_m.transpose();
    EXPECT_LT(ratio.maxCoeff(), 1.3) << object.config.dimensions_m.transpose();
    // Grasp points lie on or inside the object's box.
    for (const GraspSpec& grasp : object.config.grasps) {
      EXPECT_TRUE((grasp.p_OG.array() >= box.min_O.array() - 1e-12).all() &&
                  (grasp.p_OG.array() <= box.max_O.array() + 1e-12).all())
          << grasp.name;
      EXPECT_NEAR(grasp.approach_O.norm(), 1.0, 1e-12);
    }
  }
  EXPECT_EQ(ids.size(), BuiltinObjectNames().size());
  // The drill is an L: its body (the top bar) is longer than the handle is wide.
  const SimObject drill = BuiltinSimObject("drill");
  EXPECT_GT(drill.config.dimensions_m.y(), 2.0 * drill.config.dimensions_m.x());
  // Distinct colours across the built-ins (each has its own main colour plus greys).
  std::set<std::vector<double>> colours;
  for (const std::string& name : BuiltinObjectNames()) {
    for (const SimGeom& geom : BuiltinSimObject(name).geoms) {
      colours.insert({geom.rgba[0], geom.rgba[1], geom.rgba[2]});
    }
  }
  EXPECT_GE(colours.size(), 6u);
}

TEST(SimObjects, UnknownBuiltinNameListsTheBuiltins) {
  try {
    BuiltinSimObject("hammer");
    FAIL() << "no exception";
  } catch (const std::invalid_argument& error) {
    EXPECT_THAT(error.what(), HasSubstr("\"hammer\""));
    for (const std::string& name : BuiltinObjectNames()) {
      EXPECT_THAT(error.what(), HasSubstr("\"" + name + "\""));
    }
  }
  EXPECT_THROW(BuiltinObject("Drill"), std::invalid_argument);
  try {
    LoadSimObject("no_such_object.json");
    FAIL() << "no exception";
  } catch (const std::invalid_argument& error) {
    EXPECT_THAT(error.what(), HasSubstr("no_such_object.json"));
    EXPECT_THAT(error.what(), HasSubstr("\"pliers\""));
  }
}

TEST(SimObjects, ConfigOfABuiltinGivesItsGeomsOtherwiseABox) {
  const SimObject drill = SimObjectFromConfig(BuiltinObject("drill"));
  EXPECT_EQ(drill.geoms.size(), BuiltinSimObject("drill").geoms.size());

  ObjectConfig other = BuiltinObject("drill");
  other.dimensions_m.z() += 0.01;  // Not the built-in drill any more: a box.
  const SimObject box = SimObjectFromConfig(other);
  ASSERT_EQ(box.geoms.size(), 1u);
  EXPECT_EQ(box.geoms[0].shape, SimGeomShape::kBox);
  const geometry::Box3 bounds = SimObjectBounds(box);
  EXPECT_LT((bounds.min_O - other.Box().min_O).cwiseAbs().maxCoeff(), kDesignTolerance_m);
  EXPECT_LT((bounds.max_O - other.Box().max_O).cwiseAbs().maxCoeff(), kDesignTolerance_m);

  // An object file round trip (as RunSimCapture writes object.json) keeps the built-in.
  testing::TempDir dir;
  WriteObjectFile(dir / "tool.json", BuiltinObject("tool"));
  EXPECT_EQ(LoadSimObject((dir / "tool.json").string()).geoms.size(),
            BuiltinSimObject("tool").geoms.size());
}

TEST(SimObjects, ModelInfoMatchesAnalyticShapes) {
  // A box: the diameter is the space diagonal, exactly (its corners are sampled).
  ObjectConfig box_config;
  box_config.name = "box";
  box_config.obj_id = 5;
  box_config.dimensions_m = Eigen::Vector3d(0.1, 0.2, 0.3);
  const io::BopObjectInfo box = SimObjectModelInfo(SimObjectFromConfig(box_config));
  EXPECT_EQ(box.obj_id, 5);
  EXPECT_NEAR(box.diameter_m, std::sqrt(0.01 + 0.04 + 0.09), 1e-12);
  EXPECT_LT((box.min_m - Eigen::Vector3d(-0.05, -0.1, 0.0)).norm(), 1e-12);
  EXPECT_LT((box.size_m - box_config.dimensions_m).norm(), 1e-12);

  // A cylinder of radius r and length l lying along x: diameter sqrt((2r)^2 + l^2); the rims
  // are sampled at 720 points, so the estimate is within 1e-4 relative (documented).
  SimObject cylinder;
  cylinder.config = box_config;
  const double r = 0.02, half_length = 0.07;
  SimGeom geom;
  geom.shape = SimGeomShape::kCylinder;
  geom.size_m = Eigen::Vector3d(r, half_length, 0.0);
  geom.X_OG = geometry::RigidTransform(
      Eigen::AngleAxisd(0.5 * core::kPi, Eigen::Vector3d::UnitY()).toRotationMatrix(),
      Eigen::Vector3d(0.0, 0.0, r));
  cylinder.geoms = {geom};
  const io::BopObjectInfo info = SimObjectModelInfo(cylinder);
  const double expected = std::hypot(2.0 * r, 2.0 * half_length);
  EXPECT_NEAR(info.diameter_m, expected, 1e-4 * expected);
  EXPECT_LE(info.diameter_m, expected + 1e-15);
  EXPECT_LT((info.size_m - Eigen::Vector3d(2 * half_length, 2 * r, 2 * r)).norm(), 1e-12);
  EXPECT_LT((info.min_m - Eigen::Vector3d(-half_length, -r, 0.0)).norm(), 1e-12);

  // Built-ins: the diameter lies between the longest box edge and the box diagonal.
  for (const std::string& name : BuiltinObjectNames()) {
    const SimObject object = BuiltinSimObject(name);
    const io::BopObjectInfo builtin = SimObjectModelInfo(object);
    EXPECT_GE(builtin.diameter_m, object.config.dimensions_m.maxCoeff()) << name;
    EXPECT_LE(builtin.diameter_m, object.config.BoxDiameter() + 1e-12) << name;
  }
}

TEST(SimObjects, MeshMustBeInTheObjectFrame) {
  testing::TempDir dir;
  io::Mesh mesh = WedgeMesh(0.05, 0.08, 0.04);
  io::WritePlyMesh(dir / "wedge.ply", mesh, 1e-3);
  ObjectConfig config;
  config.name = "wedge";
  config.dimensions_m = Eigen::Vector3d(0.05, 0.08, 0.04);
  config.mesh = dir / "wedge.ply";
  config.mesh_scale_to_m = 1e-3;
  const SimObject object = SimObjectFromConfig(config);
  ASSERT_TRUE(object.mesh.has_value());
  EXPECT_EQ(object.mesh->triangles.cols(), 8);
  const geometry::Box3 bounds = SimObjectBounds(object);
  EXPECT_LT((bounds.max_O - Eigen::Vector3d(0.025, 0.04, 0.04)).norm(), 1e-9);

  // The same mesh centred on its middle (as BOP models are) reaches below the board.
  mesh.vertices.row(2).array() -= 0.02;
  io::WritePlyMesh(dir / "centred.ply", mesh, 1e-3);
  config.mesh = dir / "centred.ply";
  try {
    SimObjectFromConfig(config);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& error) {
    EXPECT_THAT(error.what(), HasSubstr("below the board"));
    EXPECT_THAT(error.what(), HasSubstr("centred.ply"));
  }
}

}  // namespace
}  // namespace graspose::rigid
