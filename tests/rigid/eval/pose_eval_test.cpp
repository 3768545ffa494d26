#include "graspose/rigid/eval/pose_eval.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <tuple>

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

#include "graspose/core/random.h"
#include "graspose/geometry/rotation.h"
#include "graspose/io/atomic_file.h"
#include "graspose/io/bop_dataset.h"
#include "graspose/io/json_config.h"
#include "graspose/io/ply.h"
#include "support/common/camera_fixtures.h"
#include "support/common/error_messages.h"
#include "support/common/geometry_matchers.h"
#include "support/common/temp_dir.h"

namespace graspose::rigid {
namespace {

namespace fs = std::filesystem;
using geometry::RigidTransform;
using ::testing::AllOf;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::Not;

// Ground truth goes through BOP text (shortest round-trip digits, mm) and rotations are
// projected onto SO(3) on reading: poses come back within ~1e-15 m and rad, so errors derived
// from them match the hand-computed values to far better than this (in m, cm, mm, deg or px).
constexpr double kTolerance = 1e-9;

// The camera of every test image: 640 x 480 px, f = 600 px, principal point on a pixel centre.
constexpr double kFocalPx = 600.0;
camera::Intrinsics TestCamera() { return testing::SquarePixels(640, 480, kFocalPx, 320, 240); }

// A box-shaped object: x in [-4, 4] cm, y in [-2, 2] cm, z in [0, 10] cm. Its corners are
// (+-0.04, +-0.02, 0 or 0.1) and its diameter sqrt(0.08^2 + 0.04^2 + 0.1^2) = sqrt(0.018) m.
const Eigen::Vector3d kBoxMin(-0.04, -0.02, 0.0);
const Eigen::Vector3d kBoxSize(0.08, 0.04, 0.1);
const double kBoxDiameter = std::sqrt(0.018);

Eigen::Matrix3d RotZ(double degrees) {
  return geometry::ExpSO3(Eigen::Vector3d::UnitZ() * degrees * M_PI / 180.0);
}

RigidTransform At(double x, double y, double z, double rot_z_deg = 0.0) {
  return RigidTransform(RotZ(rot_z_deg), Eigen::Vector3d(x, y, z));
}

// The object-frame motion X_OO' turning the model by `degrees` about its own z axis.
RigidTransform TurnZ(double degrees) { return At(0, 0, 0, degrees); }

io::BopObjectInfo BoxObject(int obj_id, const Eigen::Vector3d& min_m = kBoxMin,
                            const Eigen::Vector3d& size_m = kBoxSize) {
  io::BopObjectInfo info;
  info.obj_id = obj_id;
  info.min_m = min_m;
  info.size_m = size_m;
  info.diameter_m = size_m.norm();
  return info;
}

struct GtInstance {
  int obj_id = 1;
  RigidTransform X_CO;
  double visib_fract = 1.0;
};

// A BOP dataset in a temporary folder: <root>/models/models_info.json, <root>/test/NNNNNN/.
class TestDataset {
 public:
  explicit TestDataset(const std::vector<io::BopObjectInfo>& objects) {
    std::map<int, io::BopObjectInfo> infos;
    for (const io::BopObjectInfo& info : objects) infos.emplace(info.obj_id, info);
    io::WriteBopModelsInfo(dir_ / "models/models_info.json", infos);
  }

  fs::path root() const { return dir_.path(); }
  fs::path split() const { return dir_ / "test"; }

  // Writes scene `scene_id` with one image per entry of `images` (key: image id).
  void AddScene(int scene_id, const std::map<int, std::vector<GtInstance>>& images,
                bool with_gt_info = true) const {
    io::BopSceneWriter writer = io::BopSceneWriter::Create(io::BopSceneDir(split(), scene_id));
    for (const auto& [image_id, instances] : images) {
      io::BopImageEntry image;
      image.camera = io::BopCameraEntry::FromIntrinsics(TestCamera());
      if (with_gt_info) image.gt_info.emplace();
      for (const GtInstance& instance : instances) {
        image.gt.push_back({instance.obj_id, instance.X_CO});
        if (!with_gt_info) continue;
        io::BopGtInfo info;
        info.px_count_all = 1000;
        info.px_count_valid = 1000;
        info.px_count_visib = static_cast<int>(std::lround(1000 * instance.visib_fract));
        info.visib_fract = instance.visib_fract;
        image.gt_info->push_back(info);
      }
      writer.AddImage(image_id, std::move(image));
    }
    writer.Flush();
  }

  // Writes <root>/<folder>/obj_NNNNNN.ply with `vertices_m` ([3, N], m) in BOP's millimetres.
  void AddMesh(int obj_id, const Eigen::Matrix3Xd& vertices_m,
               const std::string& folder = "models") const {
    io::Mesh mesh;
    mesh.vertices = vertices_m;
    io::WritePlyMesh(dir_ / folder / ("obj_" + io::BopIdString(obj_id) + ".ply"), mesh, 1e-3);
  }

 private:
  testing::TempDir dir_;
};

// The planar square (+-3 cm, +-3 cm, 0): all points at one depth when the object faces the
// camera, so a sideways shift moves every projection by the same number of pixels.
Eigen::Matrix3Xd SquareVertices() {
  Eigen::Matrix3Xd vertices(3, 4);
  vertices << 0.03, -0.03, 0.03, -0.03,  //
      0.03, 0.03, -0.03, -0.03,          //
      0.0, 0.0, 0.0, 0.0;
  return vertices;
}

io::PosePrediction Predict(int im_id, const RigidTransform& X_CO, double score = 1.0,
                           int obj_id = 1, int scene_id = 0, double time_s = -1.0) {
  io::PosePrediction prediction;
  prediction.scene_id = scene_id;
  prediction.im_id = im_id;
  prediction.obj_id = obj_id;
  prediction.score = score;
  prediction.X_CO = X_CO;
  prediction.time_s = time_s;
  return prediction;
}

const ObjectPoseEval& Row(const PoseEvalResult& result, int obj_id) {
  for (const ObjectPoseEval& row : result.objects) {
    if (row.obj_id == obj_id) return row;
  }
  ADD_FAILURE() << "no row for object " << obj_id;
  static const ObjectPoseEval kNone;
  return kNone;
}

// ----- PoseEvalConfig -----

TEST(PoseEvalConfig, ValidateOrThrowNamesTheField) {
  EXPECT_NO_THROW(PoseEvalConfig().ValidateOrThrow());
  const auto message = [](auto change) {
    PoseEvalConfig config;
    change(config);
    return testing::MessageOf<std::invalid_argument>([&] { config.ValidateOrThrow(); });
  };
  EXPECT_THAT(message([](PoseEvalConfig& c) { c.min_visib_fract = 1.5; }),
              AllOf(HasSubstr("min_visib_fract"), HasSubstr("1.5")));
  EXPECT_THAT(message([](PoseEvalConfig& c) { c.max_translation_m = 0; }),
              HasSubstr("max_translation_m"));
  EXPECT_THAT(message([](PoseEvalConfig& c) { c.max_rotation_deg = -5; }),
              HasSubstr("max_rotation_deg"));
  EXPECT_THAT(message([](PoseEvalConfig& c) { c.add_fraction = std::nan(""); }),
              HasSubstr("add_fraction"));
  EXPECT_THAT(message([](PoseEvalConfig& c) {
                c.projection_2d_px = std::numeric_limits<double>::infinity();
              }),
              HasSubstr("projection_2d_px"));
  EXPECT_THAT(message([](PoseEvalConfig& c) {
                c.obj_ids = {1, -1};
              }),
              AllOf(HasSubstr("obj_ids[1]"), HasSubstr("-1")));
}

// ----- the metrics, hand-computed -----

TEST(EvaluatePoses, FiveCmFiveDegAcceptsThreeCmAndFourDegButNotSixOfEither) {
  TestDataset data({BoxObject(1)});
  const RigidTransform X_gt = At(0, 0, 0.8);
  data.AddScene(0, {{0, {{1, X_gt}}}, {1, {{1, X_gt}}}, {2, {{1, X_gt}}}});
  const std::vector<io::PosePrediction> predictions = {
      Predict(0, At(0.03, 0, 0.8, 4.0)),  // 3 cm and 4 deg: accepted
      Predict(1, At(0.06, 0, 0.8)),       // 6 cm: rejected
      Predict(2, At(0, 0, 0.8, 6.0)),     // 6 deg: rejected
  };
  const PoseEvalResult result = EvaluatePoses(data.split(), predictions);
  ASSERT_EQ(result.instances.size(), 3u);
  EXPECT_NEAR(result.instances[0].position_error_m, 0.03, kTolerance);
  EXPECT_NEAR(result.instances[0].orientation_error_deg, 4.0, kTolerance);
  EXPECT_TRUE(result.instances[0].ok_5cm5deg);
  EXPECT_NEAR(result.instances[1].position_error_m, 0.06, kTolerance);
  EXPECT_FALSE(result.instances[1].ok_5cm5deg);
  EXPECT_NEAR(result.instances[2].orientation_error_deg, 6.0, kTolerance);
  EXPECT_FALSE(result.instances[2].ok_5cm5deg);

  ASSERT_EQ(result.objects.size(), 1u);
  const ObjectPoseEval& row = result.objects[0];
  EXPECT_EQ(row.obj_id, 1);
  EXPECT_EQ(row.instances, 3);
  EXPECT_EQ(row.matched, 3);
  EXPECT_DOUBLE_EQ(row.rate_5cm5deg, 1.0 / 3.0);
  // Position errors 3, 6, 0 cm; orientation errors 4, 0, 6 deg.
  EXPECT_NEAR(row.mean_position_error_cm, 3.0, kTolerance);
  EXPECT_NEAR(row.median_position_error_cm, 3.0, kTolerance);
  EXPECT_NEAR(row.mean_orientation_error_deg, 10.0 / 3.0, kTolerance);
  EXPECT_NEAR(row.median_orientation_error_deg, 4.0, kTolerance);
  EXPECT_EQ(result.overall.instances, 3);
  EXPECT_DOUBLE_EQ(result.overall.rate_5cm5deg, 1.0 / 3.0);

  // The thresholds come from the config.
  PoseEvalConfig config;
  config.max_translation_m = 0.07;
  EXPECT_DOUBLE_EQ(EvaluatePoses(data.split(), predictions, config).objects[0].rate_5cm5deg,
                   2.0 / 3.0);
  config = PoseEvalConfig();
  config.max_rotation_deg = 7.0;
  EXPECT_DOUBLE_EQ(EvaluatePoses(data.split(), predictions, config).objects[0].rate_5cm5deg,
                   2.0 / 3.0);
}

TEST(EvaluatePoses, AddOnBoxCornersMatchesHandComputedValues) {
  TestDataset data({BoxObject(1)});
  const RigidTransform X_gt = At(0, 0, 0.8);
  data.AddScene(0, {{0, {{1, X_gt}}}, {1, {{1, X_gt}}}});
  const PoseEvalResult result = EvaluatePoses(
      data.split(), {// Every corner moves by the same 1 cm.
                     Predict(0, At(0.01, 0, 0.8)),
                     // A quarter turn about z moves corner (x, y, z) to (-y, x, z): by
                     // |(x + y, y - x)| = sqrt(2 (x^2 + y^2)) = sqrt(2 * 0.002) m for each one.
                     Predict(1, X_gt * TurnZ(90))});
  ASSERT_EQ(result.instances.size(), 2u);
  EXPECT_NEAR(result.instances[0].add_error_m, 0.01, kTolerance);
  EXPECT_NEAR(result.instances[1].add_error_m, std::sqrt(0.004), kTolerance);
  // Accepted at 10% of the diameter (13.4 mm): the 1 cm shift only.
  EXPECT_TRUE(result.instances[0].ok_add);
  EXPECT_FALSE(result.instances[1].ok_add);
  const ObjectPoseEval& row = result.objects[0];
  EXPECT_EQ(row.add_metric, "ADD");
  EXPECT_EQ(row.model_points_source, "box_corners");
  EXPECT_NEAR(row.diameter_m, kBoxDiameter, kTolerance);
  EXPECT_DOUBLE_EQ(row.rate_add, 0.5);
  EXPECT_NEAR(row.mean_add_mm, (10.0 + 1000.0 * std::sqrt(0.004)) / 2.0, kTolerance);

  // A looser threshold accepts the quarter turn too (63.2 mm < 0.5 * 134.2 mm).
  PoseEvalConfig config;
  config.add_fraction = 0.5;
  EXPECT_DOUBLE_EQ(
      EvaluatePoses(data.split(), {Predict(0, At(0.01, 0, 0.8)), Predict(1, X_gt * TurnZ(90))},
                    config)
          .objects[0]
          .rate_add,
      1.0);
}

TEST(EvaluatePoses, AddSIgnoresAFlipAboutTheSymmetryAxis) {
  // Objects 1 (discrete symmetry: half turn about z) and 3 (continuous symmetry about z) use
  // ADD-S; object 2, the same box without symmetry, ADD.
  io::BopObjectInfo discrete = BoxObject(1);
  discrete.symmetries_discrete.push_back(TurnZ(180));
  io::BopObjectInfo continuous = BoxObject(3);
  continuous.symmetries_continuous.push_back({Eigen::Vector3d::UnitZ(), Eigen::Vector3d::Zero()});
  TestDataset data({discrete, BoxObject(2), continuous});
  const RigidTransform X_1 = At(-0.2, 0, 0.8), X_2 = At(0, 0, 0.8), X_3 = At(0.2, 0, 0.8);
  data.AddScene(0, {{0, {{1, X_1}, {2, X_2}, {3, X_3}}}});
  const PoseEvalResult result = EvaluatePoses(
      data.split(), {Predict(0, X_1 * TurnZ(180), 1.0, 1), Predict(0, X_2 * TurnZ(180), 1.0, 2),
                     Predict(0, X_3 * TurnZ(180), 1.0, 3)});
  ASSERT_EQ(result.objects.size(), 3u);
  // The half turn maps the box's corners onto each other: ADD-S is 0.
  EXPECT_EQ(Row(result, 1).add_metric, "ADD-S");
  EXPECT_NEAR(Row(result, 1).mean_add_mm, 0.0, kTolerance);
  EXPECT_DOUBLE_EQ(Row(result, 1).rate_add, 1.0);
  EXPECT_EQ(Row(result, 3).add_metric, "ADD-S");
  EXPECT_NEAR(Row(result, 3).mean_add_mm, 0.0, kTolerance);
  // ADD: corner (x, y, z) goes to (-x, -y, z), 2 sqrt(x^2 + y^2) = 2 sqrt(0.002) m away.
  EXPECT_EQ(Row(result, 2).add_metric, "ADD");
  EXPECT_NEAR(Row(result, 2).mean_add_mm, 2000.0 * std::sqrt(0.002), kTolerance);
  EXPECT_DOUBLE_EQ(Row(result, 2).rate_add, 0.0);
  // 5cm/5deg knows nothing of symmetry: a half turn fails it for every object.
  EXPECT_DOUBLE_EQ(result.overall.rate_5cm5deg, 0.0);
  EXPECT_NEAR(result.overall.mean_orientation_error_deg, 180.0, kTolerance);
  EXPECT_EQ(result.overall.add_metric, "ADD(-S)");
  EXPECT_DOUBLE_EQ(result.overall.rate_add, 2.0 / 3.0);
}

TEST(EvaluatePoses, ProjectionErrorOfAKnownShift) {
  TestDataset data({BoxObject(1)});
  data.AddMesh(1, SquareVertices());
  const RigidTransform X_gt = At(0, 0, 1.0);  // the square at depth 1 m
  data.AddScene(0, {{0, {{1, X_gt}}}, {1, {{1, X_gt}}}});
  // A sideways shift dx at depth z moves every projection by f dx / z: 3 px, then 6 px.
  const PoseEvalResult result =
      EvaluatePoses(data.split(), {Predict(0, At(0.005, 0, 1.0)), Predict(1, At(0.01, 0, 1.0))});
  ASSERT_EQ(result.instances.size(), 2u);
  EXPECT_NEAR(result.instances[0].proj2d_px, 3.0, kTolerance);
  EXPECT_TRUE(result.instances[0].ok_proj2d);
  EXPECT_NEAR(result.instances[1].proj2d_px, 6.0, kTolerance);
  EXPECT_FALSE(result.instances[1].ok_proj2d);
  const ObjectPoseEval& row = result.objects[0];
  EXPECT_EQ(row.model_points_source, "mesh");
  EXPECT_DOUBLE_EQ(row.rate_proj2d, 0.5);
  EXPECT_NEAR(row.mean_proj2d_px, 4.5, kTolerance);
  // Both shifts pass 5cm/5deg and ADD at 10% of 134 mm (5 and 10 mm).
  EXPECT_DOUBLE_EQ(row.rate_5cm5deg, 1.0);
  EXPECT_DOUBLE_EQ(row.rate_add, 1.0);

  PoseEvalConfig config;
  config.projection_2d_px = 6.5;
  EXPECT_DOUBLE_EQ(
      EvaluatePoses(data.split(), {Predict(0, At(0.005, 0, 1.0)), Predict(1, At(0.01, 0, 1.0))},
                    config)
          .objects[0]
          .rate_proj2d,
      1.0);
}

TEST(EvaluatePoses, AnEstimateBehindTheCameraFailsTheTwoDTestWithoutThrowing) {
  TestDataset data({BoxObject(1)});
  data.AddScene(0, {{0, {{1, At(0, 0, 0.8)}}}});
  const PoseEvalResult result = EvaluatePoses(data.split(), {Predict(0, At(0, 0, -0.8))});
  ASSERT_EQ(result.instances.size(), 1u);
  const InstancePoseEval& instance = result.instances[0];
  EXPECT_TRUE(instance.matched);
  EXPECT_TRUE(std::isinf(instance.proj2d_px));
  EXPECT_FALSE(instance.ok_proj2d);
  EXPECT_NEAR(instance.position_error_m, 1.6, kTolerance);
  // No finite 2D error to average.
  EXPECT_EQ(result.objects[0].mean_proj2d_px, 0.0);
  EXPECT_EQ(result.objects[0].matched, 1);
}

TEST(EvaluatePoses, UsesTheMeshWhenThereIsOneElseTheBoxCorners) {
  // models_info boxes: x, y in [-5, 5] cm, z in [0, 2] cm; meshes: the +-3 cm square. Object 1
  // has its mesh in models/, object 3 only in models_eval/, object 2 none.
  const Eigen::Vector3d min(-0.05, -0.05, 0.0), size(0.1, 0.1, 0.02);
  TestDataset data({BoxObject(1, min, size), BoxObject(2, min, size), BoxObject(3, min, size)});
  data.AddMesh(1, SquareVertices());
  data.AddMesh(3, SquareVertices(), "models_eval");
  const RigidTransform X_1 = At(-0.2, 0, 0.8), X_2 = At(0, 0, 0.8), X_3 = At(0.2, 0, 0.8);
  data.AddScene(0, {{0, {{1, X_1}, {2, X_2}, {3, X_3}}}});
  // A quarter turn moves a point at distance r from the z axis by r sqrt(2): the square's
  // corners (r = 3 sqrt(2) cm) by 6 cm, the box's corners (r = 5 sqrt(2) cm) by 10 cm.
  const PoseEvalResult result = EvaluatePoses(
      data.split(), {Predict(0, X_1 * TurnZ(90), 1.0, 1), Predict(0, X_2 * TurnZ(90), 1.0, 2),
                     Predict(0, X_3 * TurnZ(90), 1.0, 3)});
  EXPECT_EQ(Row(result, 1).model_points_source, "mesh");
  EXPECT_NEAR(Row(result, 1).mean_add_mm, 60.0, kTolerance);
  EXPECT_EQ(Row(result, 2).model_points_source, "box_corners");
  EXPECT_NEAR(Row(result, 2).mean_add_mm, 100.0, kTolerance);
  EXPECT_EQ(Row(result, 3).model_points_source, "mesh");
  EXPECT_NEAR(Row(result, 3).mean_add_mm, 60.0, kTolerance);
  EXPECT_EQ(result.overall.model_points_source, "");

  const std::string markdown = ToMarkdown(result);
  EXPECT_THAT(markdown, HasSubstr("obj_000002: no mesh"));
  EXPECT_THAT(markdown, HasSubstr("8 corners"));
  EXPECT_THAT(markdown, Not(HasSubstr("obj_000001: no mesh")));
  EXPECT_THAT(markdown, Not(HasSubstr("obj_000003: no mesh")));
}

// ----- matching -----

TEST(EvaluatePoses, MatchesGreedilyByScoreToTheNearestFreeInstance) {
  TestDataset data({BoxObject(1)});
  const RigidTransform X_left = At(-0.1, 0, 0.8), X_right = At(0.1, 0, 0.8);
  data.AddScene(0, {{0, {{1, X_left}, {1, X_right}}}, {1, {{1, X_left}, {1, X_right}}}});
  const std::vector<io::PosePrediction> predictions = {
      // Image 0: the exact estimate of the right instance comes last by score, after the right
      // instance was taken: a duplicate.
      Predict(0, X_right, 0.5),
      Predict(0, At(0.11, 0, 0.8), 0.9),   // 1 cm from the right instance
      Predict(0, At(-0.08, 0, 0.8), 0.8),  // 2 cm from the left instance
      // Image 1: one estimate, nearest to the right instance (listed second).
      Predict(1, At(0.09, 0, 0.8), 1.0),
      // No such image, no such object.
      Predict(5, X_left),
      Predict(0, X_left, 1.0, /*obj_id=*/9),
  };
  const PoseEvalResult result = EvaluatePoses(data.split(), predictions);
  ASSERT_EQ(result.instances.size(), 4u);
  const InstancePoseEval& left0 = result.instances[0];
  const InstancePoseEval& right0 = result.instances[1];
  EXPECT_EQ(left0.gt_index, 0);
  EXPECT_TRUE(left0.matched);
  EXPECT_DOUBLE_EQ(left0.score, 0.8);
  EXPECT_NEAR(left0.position_error_m, 0.02, kTolerance);
  EXPECT_EQ(right0.gt_index, 1);
  EXPECT_DOUBLE_EQ(right0.score, 0.9);
  EXPECT_NEAR(right0.position_error_m, 0.01, kTolerance);
  const InstancePoseEval& left1 = result.instances[2];
  const InstancePoseEval& right1 = result.instances[3];
  EXPECT_EQ(left1.im_id, 1);
  EXPECT_FALSE(left1.matched);
  EXPECT_TRUE(right1.matched);
  EXPECT_NEAR(right1.position_error_m, 0.01, kTolerance);
  // The duplicate, the wrong image and the wrong object.
  EXPECT_EQ(result.unmatched_predictions, 3);
  EXPECT_EQ(result.overall.matched, 3);
  EXPECT_DOUBLE_EQ(result.overall.rate_5cm5deg, 0.75);
}

TEST(EvaluatePoses, MissingPredictionsCountAsFailuresAndStayOutOfTheMeans) {
  TestDataset data({BoxObject(1)});
  const RigidTransform X_gt = At(0, 0, 0.8);
  data.AddScene(0, {{0, {{1, X_gt}}}, {1, {{1, X_gt}}}, {2, {{1, X_gt}}}});
  data.AddScene(3, {{0, {{1, X_gt}}}});
  const PoseEvalResult result =
      EvaluatePoses(data.split(), {Predict(0, X_gt), Predict(1, At(0.03, 0, 0.8))});
  ASSERT_EQ(result.instances.size(), 4u);
  EXPECT_EQ(result.instances[3].scene_id, 3);
  for (int k : {2, 3}) {
    const InstancePoseEval& missing = result.instances[k];
    EXPECT_FALSE(missing.matched);
    EXPECT_EQ(missing.score, 0.0);
    EXPECT_EQ(missing.position_error_m, 0.0);
    EXPECT_FALSE(missing.ok_5cm5deg || missing.ok_add || missing.ok_proj2d);
  }
  const ObjectPoseEval& row = result.objects[0];
  EXPECT_EQ(row.instances, 4);
  EXPECT_EQ(row.matched, 2);
  // Both matched estimates pass 5cm/5deg; only the exact one passes ADD (3 cm > 13.4 mm) and
  // 2D (3 cm at 0.8-0.9 m is about 21 px).
  EXPECT_DOUBLE_EQ(row.rate_5cm5deg, 0.5);
  EXPECT_DOUBLE_EQ(row.rate_add, 0.25);
  EXPECT_DOUBLE_EQ(row.rate_proj2d, 0.25);
  EXPECT_NEAR(row.mean_position_error_cm, 1.5, kTolerance);
  EXPECT_NEAR(row.mean_add_mm, 15.0, kTolerance);
  EXPECT_EQ(result.unmatched_predictions, 0);
}

TEST(EvaluatePoses, SkipsInstancesBelowMinVisibFractWithoutLettingThemStealEstimates) {
  TestDataset data({BoxObject(1)});
  const RigidTransform X_hidden = At(-0.1, 0, 0.8), X_visible = At(0.1, 0, 0.8);
  data.AddScene(0, {{0, {{1, X_hidden, 0.05}, {1, X_visible, 0.5}}}});
  const std::vector<io::PosePrediction> predictions = {Predict(0, X_hidden, 0.9),
                                                       Predict(0, At(0.11, 0, 0.8), 0.5)};

  // Default 0.1: only the visible instance counts, and it keeps its own estimate.
  PoseEvalResult result = EvaluatePoses(data.split(), predictions);
  ASSERT_EQ(result.instances.size(), 1u);
  EXPECT_EQ(result.instances[0].gt_index, 1);
  EXPECT_TRUE(result.instances[0].matched);
  EXPECT_NEAR(result.instances[0].position_error_m, 0.01, kTolerance);
  EXPECT_EQ(result.unmatched_predictions, 1);

  PoseEvalConfig config;
  config.min_visib_fract = 0.0;
  result = EvaluatePoses(data.split(), predictions, config);
  ASSERT_EQ(result.instances.size(), 2u);
  EXPECT_NEAR(result.instances[0].position_error_m, 0.0, kTolerance);
  EXPECT_EQ(result.unmatched_predictions, 0);

  config.min_visib_fract = 0.6;
  result = EvaluatePoses(data.split(), predictions, config);
  EXPECT_TRUE(result.instances.empty());
  ASSERT_EQ(result.objects.size(), 1u);
  EXPECT_EQ(result.objects[0].instances, 0);
  EXPECT_EQ(result.objects[0].rate_5cm5deg, 0.0);
  EXPECT_EQ(result.unmatched_predictions, 2);
}

TEST(EvaluatePoses, WithoutSceneGtInfoEveryInstanceIsEvaluated) {
  TestDataset data({BoxObject(1)});
  data.AddScene(0, {{0, {{1, At(-0.1, 0, 0.8)}, {1, At(0.1, 0, 0.8)}}}}, /*with_gt_info=*/false);
  PoseEvalConfig config;
  config.min_visib_fract = 1.0;
  EXPECT_EQ(EvaluatePoses(data.split(), {}, config).instances.size(), 2u);
}

TEST(EvaluatePoses, ObjIdsRestrictTheObjects) {
  TestDataset data({BoxObject(1), BoxObject(2)});
  data.AddScene(0, {{0, {{1, At(-0.1, 0, 0.8)}, {2, At(0.1, 0, 0.8)}}}});
  const std::vector<io::PosePrediction> predictions = {Predict(0, At(-0.1, 0, 0.8), 1.0, 1),
                                                       Predict(0, At(0.1, 0, 0.8), 1.0, 2)};
  EXPECT_EQ(EvaluatePoses(data.split(), predictions).objects.size(), 2u);
  PoseEvalConfig config;
  config.obj_ids = {2};
  const PoseEvalResult result = EvaluatePoses(data.split(), predictions, config);
  ASSERT_EQ(result.objects.size(), 1u);
  EXPECT_EQ(result.objects[0].obj_id, 2);
  ASSERT_EQ(result.instances.size(), 1u);
  EXPECT_EQ(result.instances[0].obj_id, 2);
  EXPECT_EQ(result.unmatched_predictions, 1);  // the estimate of object 1

  config.obj_ids = {7};
  EXPECT_THAT(testing::MessageOf<std::invalid_argument>(
                  [&] { EvaluatePoses(data.split(), predictions, config); }),
              AllOf(HasSubstr("obj_ids"), HasSubstr("object 7"), HasSubstr("no ground truth")));
}

TEST(EvaluatePoses, MeanTimeIsPerImage) {
  TestDataset data({BoxObject(1)});
  const RigidTransform X_gt = At(0, 0, 0.8);
  data.AddScene(0, {{0, {{1, X_gt}, {1, At(0.2, 0, 0.8)}}}, {1, {{1, X_gt}}}, {2, {{1, X_gt}}}});
  EXPECT_EQ(EvaluatePoses(data.split(), {Predict(0, X_gt)}).mean_time_s, -1.0);
  // Image 0 took 0.2 s (two estimates), image 1 0.4 s; image 2's time is unknown.
  const PoseEvalResult result = EvaluatePoses(
      data.split(), {Predict(0, X_gt, 1.0, 1, 0, 0.2), Predict(0, At(0.2, 0, 0.8), 0.5, 1, 0, 0.2),
                     Predict(1, X_gt, 1.0, 1, 0, 0.4), Predict(2, X_gt, 1.0, 1, 0)});
  EXPECT_NEAR(result.mean_time_s, 0.3, 1e-15);
}

TEST(EvaluatePoses, BadSplitsAreClearErrors) {
  {
    TestDataset data({BoxObject(1)});
    fs::create_directories(data.split());
    EXPECT_THAT(testing::MessageOf<std::invalid_argument>([&] { EvaluatePoses(data.split(), {}); }),
                AllOf(HasSubstr(data.split().string()), HasSubstr("no scene")));
    EXPECT_THROW(EvaluatePoses(data.root() / "missing", {}), std::invalid_argument);
  }
  {
    TestDataset data({BoxObject(1)});
    data.AddScene(0, {{0, {{1, At(0, 0, 0.8)}}}});
    fs::remove(io::BopSceneDir(data.split(), 0) / io::kBopSceneGtFile);
    EXPECT_THAT(testing::MessageOf<std::invalid_argument>([&] { EvaluatePoses(data.split(), {}); }),
                HasSubstr(io::kBopSceneGtFile));
  }
  {
    TestDataset data({BoxObject(1)});
    data.AddScene(0, {{0, {{1, At(0, 0, 0.8)}, {2, At(0.1, 0, 0.8)}}}});
    EXPECT_THAT(testing::MessageOf<std::invalid_argument>([&] { EvaluatePoses(data.split(), {}); }),
                AllOf(HasSubstr((data.root() / "models/models_info.json").string()),
                      HasSubstr("object 2")));
    fs::remove(data.root() / "models/models_info.json");
    EXPECT_THAT(testing::MessageOf<std::invalid_argument>([&] { EvaluatePoses(data.split(), {}); }),
                AllOf(HasSubstr("models_info.json"), HasSubstr("models_eval")));
  }
  {
    TestDataset data({BoxObject(1)});
    data.AddScene(0, {{0, {{1, At(0, 0, 0.8)}}}});
    PoseEvalConfig config;
    config.min_visib_fract = -0.1;
    EXPECT_THROW(EvaluatePoses(data.split(), {}, config), std::invalid_argument);
  }
}

TEST(PoseEvalReport, WritesJsonMarkdownAndInstanceCsv) {
  TestDataset data({BoxObject(1), BoxObject(2)});
  const RigidTransform X_gt = At(0, 0, 0.8);
  data.AddScene(0, {{0, {{1, X_gt}, {2, At(0.2, 0, 0.8)}}}, {1, {{1, X_gt}}}});
  const PoseEvalResult result =
      EvaluatePoses(data.split(), {Predict(0, At(0.01, 0, 0.8), 0.75, 1, 0, 0.5)});

  const nlohmann::json json = ToJson(result);
  EXPECT_EQ(json["split_dir"], data.split().string());
  EXPECT_EQ(json["config"]["min_visib_fract"], 0.1);
  ASSERT_EQ(json["objects"].size(), 2u);
  EXPECT_EQ(json["objects"][0]["obj_id"], 1);
  EXPECT_EQ(json["objects"][0]["instances"], 2);
  EXPECT_EQ(json["objects"][0]["matched"], 1);
  EXPECT_EQ(json["objects"][0]["rate_5cm5deg"], 0.5);
  EXPECT_EQ(json["objects"][0]["model_points_source"], "box_corners");
  EXPECT_EQ(json["objects"][1]["matched"], 0);
  EXPECT_EQ(json["overall"]["instances"], 3);
  EXPECT_EQ(json["overall"]["obj_id"], 0);
  EXPECT_EQ(json["evaluated_instances"], 3);
  EXPECT_EQ(json["unmatched_predictions"], 0);
  EXPECT_EQ(json["mean_time_s"], 0.5);
  EXPECT_FALSE(json.contains("instances"));

  testing::TempDir out;
  WritePoseEvalReport(out / "report", result, {{1, "drill"}});
  EXPECT_THAT(testing::FileNames(out / "report"),
              ElementsAre("eval.json", "eval.md", "instances.csv"));
  EXPECT_EQ(io::ReadJsonFile(out / "report/eval.json"), json);

  const std::string markdown = io::ReadFileToString(out / "report/eval.md");
  EXPECT_EQ(markdown, ToMarkdown(result, {{1, "drill"}}));
  EXPECT_THAT(markdown, HasSubstr("| Object | Instances | 5cm/5deg (%) | ADD(-S) 10% (%) | "
                                  "2D 5 px (%) |"));
  // drill: 2 instances, the matched one 1 cm off passes 5cm/5deg and ADD (10 mm < 13.4 mm)
  // but not 2D (about 7 px).
  EXPECT_THAT(markdown, HasSubstr("| drill | 2 | 50.0 | 50.0 | 0.0 |"));
  EXPECT_THAT(markdown, HasSubstr("| obj_000002 | 1 | 0.0 | 0.0 | 0.0 |"));
  EXPECT_THAT(markdown, HasSubstr("| all | 3 | 33.3 | 33.3 | 0.0 |"));
  EXPECT_THAT(markdown, HasSubstr("| drill | 1 | 1.00 | 0.00 |"));
  EXPECT_THAT(markdown, HasSubstr("| obj_000002 | 0 | n/a | n/a |"));
  EXPECT_THAT(markdown, HasSubstr("| all | 1 | 1.00 | 0.00 |"));
  EXPECT_THAT(markdown, HasSubstr("drill: no mesh"));

  const std::string csv = io::ReadFileToString(out / "report/instances.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 4);
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "scene_id,im_id,obj_id,gt_index,matched,score,position_error_m,"
            "orientation_error_deg,add_error_m,proj2d_px,ok_5cm5deg,ok_add,ok_proj2d,"
            "view_elevation_deg");
  EXPECT_THAT(csv, HasSubstr("\n0,0,1,0,1,0.75,"));
  EXPECT_THAT(csv, HasSubstr(",1,1,0,"));
  EXPECT_THAT(csv, HasSubstr("\n0,0,2,1,0,0.0,0.0,0.0,0.0,0.0,0,0,0,"));
  EXPECT_THAT(csv, HasSubstr("\n0,1,1,0,0,0.0,0.0,0.0,0.0,0.0,0,0,0,"));
}

TEST(PoseEvalReport, RotationBreakdownSeparatesFlipsAndBandsByElevation) {
  PoseEvalResult result;
  // (elevation, matched, orientation error, within 5cm/5deg)
  const std::vector<std::tuple<double, bool, double, bool>> cases = {
      {-10, true, 2, true},  {10, true, 10, false},   {30, true, 170, false},
      {30, true, 20, false}, {50, false, 0, false},   {80, true, 100, false},
      {85, true, 4, true},   {89.9, true, 140, false}};
  for (const auto& [elevation, matched, error, ok] : cases) {
    InstancePoseEval instance;
    instance.view_elevation_deg = elevation;
    instance.matched = matched;
    instance.orientation_error_deg = error;
    instance.ok_5cm5deg = ok;
    result.instances.push_back(instance);
  }
  const RotationBreakdown breakdown = BreakdownRotations(result);
  EXPECT_EQ(breakdown.classes, (std::array<int, 6>{2, 1, 1, 0, 1, 2}));
  ASSERT_EQ(breakdown.bands.size(), 5u);
  EXPECT_EQ(breakdown.bands[0].instances, 1);  // below the x-y plane
  EXPECT_EQ(breakdown.bands[2].instances, 2);  // 20-40
  EXPECT_EQ(breakdown.bands[2].flips, 1);
  EXPECT_EQ(breakdown.bands[3].matched, 0);    // 40-60: one unmatched
  EXPECT_EQ(breakdown.bands[4].instances, 3);  // 60-90
  EXPECT_EQ(breakdown.bands[4].flips, 1);
  EXPECT_DOUBLE_EQ(breakdown.bands[4].median_orientation_error_deg, 100.0);
  EXPECT_NEAR(breakdown.bands[4].rate_5cm5deg, 1.0 / 3.0, 1e-12);
  result.overall.matched = 7;
  EXPECT_THAT(ToMarkdown(result), HasSubstr("| 2 | 1 | 1 | 0 | 1 | 2 |"));
  EXPECT_EQ(ToJson(result).at("rotation_breakdown").at("by_view_elevation").size(), 5u);
}

TEST(PoseEvalReport, MarkdownTitlesFollowTheConfigAndEscapeNames) {
  TestDataset data({BoxObject(1)});
  data.AddScene(0, {{0, {{1, At(0, 0, 0.8)}}}});
  PoseEvalConfig config;
  config.max_translation_m = 0.02;
  config.max_rotation_deg = 2.0;
  config.add_fraction = 0.05;
  config.projection_2d_px = 10.0;
  const std::string markdown =
      ToMarkdown(EvaluatePoses(data.split(), {}, config), {{1, "odd|name"}});
  EXPECT_THAT(markdown, HasSubstr("| 2cm/2deg (%) | ADD(-S) 5% (%) | 2D 10 px (%) |"));
  EXPECT_THAT(markdown, HasSubstr("| odd\\|name | 1 | 0.0 |"));
}

}  // namespace
}  // namespace graspose::rigid
