#include "graspose/rigid/eval/label_eval.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "graspose/geometry/rotation.h"
#include "graspose/io/atomic_file.h"
#include "graspose/io/bop_dataset.h"
#include "graspose/io/json_config.h"
#include "support/common/temp_dir.h"

namespace graspose::rigid {
namespace {

using ::testing::HasSubstr;

// Poses go through BOP text (17 significant digits in mm); errors come back to ~1e-9.
constexpr double kRoundTripTolerance = 1e-6;

io::BopImageEntry Image(const geometry::RigidTransform& X_CO, int obj_id = 1) {
  camera::Intrinsics intrinsics;
  intrinsics.width_px = 640;
  intrinsics.height_px = 480;
  intrinsics.fx = intrinsics.fy = 600;
  intrinsics.cx = 319.5;
  intrinsics.cy = 239.5;
  io::BopImageEntry image;
  image.camera = io::BopCameraEntry::FromIntrinsics(intrinsics);
  image.gt.push_back({obj_id, X_CO});
  return image;
}

geometry::RigidTransform Pose(double z) {
  return geometry::RigidTransform(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, z));
}

TEST(LabelEval, ErrorsFractionsAndEligibleFrames) {
  testing::TempDir dir;
  auto gt = io::BopSceneWriter::Create(dir / "gt/000000");
  auto labels = io::BopSceneWriter::Create(dir / "labels/000000");
  nlohmann::json visible;
  for (int i = 0; i < 10; ++i) {
    gt.AddImage(i, Image(Pose(1.0)));
    visible[std::to_string(i)] = i < 8 ? 6 : 2;  // frames 8, 9 show too few markers
    if (i == 3 || i == 9) continue;              // not labelled
    // Label i is i mm too far and rotated by i * 0.1 deg about x.
    const double angle = i * 0.1 * M_PI / 180.0;
    const geometry::RigidTransform X(geometry::ExpSO3(Eigen::Vector3d(angle, 0, 0)),
                                     Eigen::Vector3d(0, 0, 1.0 + i * 0.001));
    labels.AddImage(i, Image(X));
  }
  labels.AddImage(42, Image(Pose(1.0)));  // an image the ground truth does not have
  gt.Flush();
  labels.Flush();
  io::WriteJsonFile(dir / "gt/000000" / kVisibleMarkersFile, visible);

  const LabelEvalResult result = EvaluateLabels(dir / "labels", dir / "gt");
  EXPECT_EQ(result.obj_id, 1);
  EXPECT_EQ(result.gt_frames, 10);
  EXPECT_EQ(result.labelled_frames, 8);
  EXPECT_DOUBLE_EQ(result.labelled_fraction, 0.8);
  EXPECT_EQ(result.labelled_without_gt, 1);
  ASSERT_TRUE(result.eligible_frames.has_value());
  EXPECT_EQ(*result.eligible_frames, 8);
  EXPECT_EQ(*result.eligible_labelled, 7);
  // Labelled i: 0 1 2 4 5 6 7 8 -> errors in mm; median (4 + 5) / 2, max 8.
  EXPECT_NEAR(result.translation_mm.median, 4.5, kRoundTripTolerance);
  EXPECT_NEAR(result.translation_mm.max, 8.0, kRoundTripTolerance);
  EXPECT_NEAR(result.rotation_deg.max, 0.8, kRoundTripTolerance);

  const nlohmann::json json = ToJson(result);
  EXPECT_DOUBLE_EQ(json["eligible_labelled_fraction"].get<double>(), 7.0 / 8.0);

  WriteLabelEvalCsv(dir / "frames.csv", result);
  const std::string csv = io::ReadFileToString(dir / "frames.csv");
  EXPECT_THAT(csv, HasSubstr("scene_id,image_id,labelled"));
  EXPECT_THAT(csv, HasSubstr("0,3,0,6,,\n"));
  EXPECT_THAT(csv, HasSubstr("0,5,1,6,5.000000,0.500000\n"));
}

TEST(LabelEval, WorksOnSceneFoldersAndWithoutMarkerCounts) {
  testing::TempDir dir;
  auto gt = io::BopSceneWriter::Create(dir / "gt/000004");
  auto labels = io::BopSceneWriter::Create(dir / "labels/000004");
  gt.AddImage(0, Image(Pose(0.5)));
  labels.AddImage(0, Image(Pose(0.502)));
  gt.Flush();
  labels.Flush();
  const LabelEvalResult result = EvaluateLabels(dir / "labels/000004", dir / "gt/000004");
  EXPECT_EQ(result.labelled_frames, 1);
  EXPECT_FALSE(result.eligible_frames.has_value());
  EXPECT_NEAR(result.translation_mm.max, 2.0, kRoundTripTolerance);
}

TEST(LabelEval, AmbiguousOrMissingObjectIsAClearError) {
  testing::TempDir dir;
  auto gt = io::BopSceneWriter::Create(dir / "gt/000000");
  gt.AddImage(0, Image(Pose(1.0), 1));
  gt.AddImage(1, Image(Pose(1.0), 2));
  gt.Flush();
  io::BopSceneWriter::Create(dir / "labels/000000").Flush();
  try {
    EvaluateLabels(dir / "labels", dir / "gt");
    FAIL();
  } catch (const std::invalid_argument& error) {
    EXPECT_THAT(error.what(), HasSubstr("2 objects"));
  }
  LabelEvalConfig config;
  config.obj_id = 7;
  EXPECT_THROW(EvaluateLabels(dir / "labels", dir / "gt", config), std::invalid_argument);
  std::filesystem::create_directories(dir / "empty");
  EXPECT_THROW(EvaluateLabels(dir / "labels", dir / "empty"), std::invalid_argument);
}

}  // namespace
}  // namespace graspose::rigid
