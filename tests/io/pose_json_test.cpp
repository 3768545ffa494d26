// Poses in JSON (pose_json.h): both layouts round-trip, and bad records name the field.
#include "graspose/io/pose_json.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <stdexcept>

#include "graspose/core/math.h"
#include "support/common/error_messages.h"

namespace graspose::io {
namespace {

using nlohmann::json;
using ::testing::HasSubstr;
using testing::MessageOf;

geometry::RigidTransform Example() {
  return geometry::RigidTransform(
      Eigen::AngleAxisd(0.3 * core::kPi, Eigen::Vector3d(1, 2, 3).normalized()).matrix(),
      Eigen::Vector3d(0.1, -0.25, 1.5));
}

TEST(PoseToJson, RotationRowMajorAndTranslationInMetres) {
  Eigen::Matrix3d R;
  R << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  const json pose = PoseToJson(geometry::RigidTransform(R, Eigen::Vector3d(1, 2, 3)));
  EXPECT_EQ(pose.at("R"), json({0, -1, 0, 1, 0, 0, 0, 0, 1}));
  EXPECT_EQ(pose.at("t_m"), json({1, 2, 3}));
  EXPECT_TRUE(PoseToJson(geometry::RigidTransform(), "R_row_major").contains("R_row_major"));
}

TEST(ReadPoseFields, ReadsBothLayoutsBackExactly) {
  const geometry::RigidTransform X = Example();
  const json pose = PoseToJson(X);
  const geometry::RigidTransform from_pose = ReadPoseFields(JsonFields(pose, "pose.json"));
  EXPECT_EQ(from_pose.ToMatrix4(), X.ToMatrix4());
  const json matrix = {{"matrix", Matrix4ToJson(X)}};
  const geometry::RigidTransform from_matrix = ReadPoseFields(JsonFields(matrix, "pose.json"));
  EXPECT_EQ(from_matrix.ToMatrix4(), X.ToMatrix4());
  EXPECT_EQ(Matrix4FromJson(Matrix4ToJson(X)).ToMatrix4(), X.ToMatrix4());
}

TEST(ReadPoseFields, NamesTheFileAndTheFieldOfABadPose) {
  const json short_t = {{"R", {1, 0, 0, 0, 1, 0, 0, 0, 1}}, {"t_m", {1, 2}}};
  EXPECT_THAT(MessageOf<std::invalid_argument>(
                  [&] { ReadPoseFields(JsonFields(short_t, "hand_eye.json")); }),
              HasSubstr("hand_eye.json: field \"t_m\": expected an array of 3 numbers"));
  const json not_rotation = {{"R", {1, 0, 0, 0, 2, 0, 0, 0, 1}}, {"t_m", {1, 2, 3}}};
  EXPECT_THAT(MessageOf<std::invalid_argument>(
                  [&] { ReadPoseFields(JsonFields(not_rotation, "hand_eye.json")); }),
              HasSubstr("hand_eye.json: field \"R\""));
  const json extra = {{"R", {1, 0, 0, 0, 1, 0, 0, 0, 1}}, {"t_m", {1, 2, 3}}, {"T", 1}};
  EXPECT_THAT(
      MessageOf<std::invalid_argument>([&] { ReadPoseFields(JsonFields(extra, "a.json")); }),
      HasSubstr("unknown field \"T\""));
  json bad_row = Matrix4ToJson(Example());
  bad_row[12] = 1.0;
  const json bad_matrix = {{"matrix", bad_row}};
  EXPECT_THAT(
      MessageOf<std::invalid_argument>([&] { ReadPoseFields(JsonFields(bad_matrix, "a.json")); }),
      HasSubstr("a.json: field \"matrix\""));
}

TEST(Matrix4FromJson, RejectsAWrongCountOrANonNumber) {
  EXPECT_THAT(MessageOf<std::invalid_argument>([] {
                Matrix4FromJson(json::array({1, 2}));
              }),
              HasSubstr("16 numbers"));
  json values = Matrix4ToJson(Example());
  values[5] = "x";
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { Matrix4FromJson(values); }),
              HasSubstr("at [5]"));
}

}  // namespace
}  // namespace graspose::io
