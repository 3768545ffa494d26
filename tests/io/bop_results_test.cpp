// The BOP challenge results CSV (bop_results.h): exact round trips, bop_toolkit's line format,
// quoted fields and CRLF, and bad content named by line and field.
#include "graspose/io/bop_results.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "graspose/core/random.h"
#include "graspose/geometry/rotation.h"
#include "graspose/io/atomic_file.h"
#include "graspose/io/bop_dataset.h"
#include "support/common/error_messages.h"
#include "support/common/geometry_matchers.h"
#include "support/common/temp_dir.h"

namespace graspose::io {
namespace {

namespace fs = std::filesystem;
using geometry::RigidTransform;
using ::testing::AllOf;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::Not;

// A CSV round trip moves a rotation by the SVD projection (a few ulp) and a translation by the
// mm -> m division (one ulp): 1e-12 rad and m leave three orders of magnitude of headroom.
constexpr double kCsvPoseTolerance = 1e-12;

// At (x, y, z) m, turned by rot_z_deg about the camera's z.
RigidTransform At(double x, double y, double z, double rot_z_deg = 0.0) {
  return RigidTransform(geometry::ExpSO3(Eigen::Vector3d::UnitZ() * rot_z_deg * M_PI / 180.0),
                        Eigen::Vector3d(x, y, z));
}

PosePrediction Predict(int im_id, const RigidTransform& X_CO, double score = 1.0, int obj_id = 1,
                       int scene_id = 0, double time_s = -1.0) {
  PosePrediction prediction;
  prediction.scene_id = scene_id;
  prediction.im_id = im_id;
  prediction.obj_id = obj_id;
  prediction.score = score;
  prediction.X_CO = X_CO;
  prediction.time_s = time_s;
  return prediction;
}

std::vector<PosePrediction> CsvTestPredictions() {
  // Rotations with exact 0 and +-1 entries, at pi, just below pi and tiny; then seeded random
  // ones. Scores and times with long and short decimal expansions.
  const auto about = [](double angle, const Eigen::Vector3d& axis) {
    return geometry::ExpSO3(angle * axis.normalized());
  };
  std::vector<RigidTransform> poses = {
      RigidTransform(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 1)),
      RigidTransform(about(M_PI, Eigen::Vector3d::UnitX()), Eigen::Vector3d(0.1, -0.2, 0.7)),
      RigidTransform(about(M_PI - 1e-7, Eigen::Vector3d(1, 2, 3)), Eigen::Vector3d(1e-6, 0, 5)),
      RigidTransform(about(1e-8, Eigen::Vector3d(0, 1, 1)), Eigen::Vector3d(-3, 4, 12.5)),
      RigidTransform(about(M_PI / 2, Eigen::Vector3d::UnitZ()), Eigen::Vector3d(0, 0, 0)),
  };
  core::Rng rng(20240611);
  for (int i = 0; i < 40; ++i) {
    poses.emplace_back(
        geometry::UniformRandomRotation(rng),
        Eigen::Vector3d(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(0.1, 4)));
  }
  const std::vector<double> scores = {1.0, 1.0 / 3.0, 0.1, -5.5, 0.0, 1e-300, 123456789.125};
  const std::vector<double> times = {-1.0, 0.0, 0.123456789, 1e-5, 2.0 / 3.0};
  std::vector<PosePrediction> predictions;
  for (size_t i = 0; i < poses.size(); ++i) {
    PosePrediction p;
    p.scene_id = i == 0 ? kBopMaxId : static_cast<int>(i % 3);
    p.im_id = static_cast<int>(i * 7);
    p.obj_id = i == 1 ? 0 : static_cast<int>(1 + i % 5);
    p.score = i < scores.size() ? scores[i] : rng.Uniform(0, 1);
    p.time_s = i < times.size() ? times[i] : rng.Uniform(0, 2);
    p.X_CO = poses[i];
    predictions.push_back(p);
  }
  return predictions;
}

TEST(BopResultsCsv, WriteThenReadRoundTrips) {
  graspose::testing::TempDir dir;
  const std::vector<PosePrediction> predictions = CsvTestPredictions();
  WriteBopResultsCsv(dir / "results.csv", predictions);
  EXPECT_THAT(graspose::testing::FileNames(dir.path()), ElementsAre("results.csv"));
  const std::vector<PosePrediction> read = ReadBopResultsCsv(dir / "results.csv");
  ASSERT_EQ(read.size(), predictions.size());
  for (size_t i = 0; i < read.size(); ++i) {
    SCOPED_TRACE("prediction " + std::to_string(i));
    EXPECT_EQ(read[i].scene_id, predictions[i].scene_id);
    EXPECT_EQ(read[i].im_id, predictions[i].im_id);
    EXPECT_EQ(read[i].obj_id, predictions[i].obj_id);
    // Shortest round-trip text: the same doubles, bit for bit.
    EXPECT_EQ(read[i].score, predictions[i].score);
    EXPECT_EQ(read[i].time_s, predictions[i].time_s);
    EXPECT_THAT(read[i].X_CO, graspose::testing::IsNearTransform(
                                  predictions[i].X_CO, kCsvPoseTolerance, kCsvPoseTolerance));
  }
  // An empty list is a header alone.
  WriteBopResultsCsv(dir / "empty.csv", {});
  EXPECT_EQ(ReadFileToString(dir / "empty.csv"), "scene_id,im_id,obj_id,score,R,t,time\n");
  EXPECT_TRUE(ReadBopResultsCsv(dir / "empty.csv").empty());
}

TEST(BopResultsCsv, WritesBopToolkitLinesWithShortestNumbers) {
  graspose::testing::TempDir dir;
  PosePrediction a = Predict(2, At(0.0105, -0.2, 0.7), 0.5, 3, 1, 0.25);
  PosePrediction b = Predict(4, At(0, 0, 1.0, 90.0), 1.0 / 3.0, 5, 0);
  // ExpSO3 leaves ~1e-17 where the quarter turn has exact zeros; write exact ones.
  Eigen::Matrix3d R;
  R << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  b.X_CO = RigidTransform(R, Eigen::Vector3d(0, 0, 1));
  WriteBopResultsCsv(dir / "results.csv", {a, b});
  EXPECT_EQ(ReadFileToString(dir / "results.csv"),
            "scene_id,im_id,obj_id,score,R,t,time\n"
            "1,2,3,0.5,1.0 0.0 0.0 0.0 1.0 0.0 0.0 0.0 1.0,10.5 -200.0 700.0,0.25\n"
            "0,4,5,0.3333333333333333,0.0 -1.0 0.0 1.0 0.0 0.0 0.0 0.0 1.0,0.0 0.0 1000.0,-1.0\n");
}

TEST(BopResultsCsv, ReadsQuotedFieldsBlankLinesAndCrlf) {
  graspose::testing::TempDir dir;
  WriteFileAtomically(dir / "results.csv",
                      "\xEF\xBB\xBF"  // a UTF-8 byte order mark
                      "\"scene_id\",\"im_id\",\"obj_id\",\"score\",\"R\",\"t\",\"time\"\r\n"
                      "\r\n"
                      "48,1,2,0.9,\"1 0 0 0 1 0 0 0 1\",\"1.5 -2 300\",0.05\r\n"
                      "   \n"
                      // 6-decimal rotation text, as bop_toolkit writes it: projected onto SO(3).
                      "\"48\" , 2 ,2,1e-3, 0.999999 0 0 0 1 0 0 0 1 ,0 0 1000,-1");
  const std::vector<PosePrediction> read = ReadBopResultsCsv(dir / "results.csv");
  ASSERT_EQ(read.size(), 2u);
  EXPECT_EQ(read[0].scene_id, 48);
  EXPECT_EQ(read[0].im_id, 1);
  EXPECT_EQ(read[0].obj_id, 2);
  EXPECT_EQ(read[0].score, 0.9);
  EXPECT_EQ(read[0].time_s, 0.05);
  EXPECT_EQ(read[0].X_CO.translation(), Eigen::Vector3d(0.0015, -0.002, 0.3));
  EXPECT_EQ(read[1].im_id, 2);
  EXPECT_EQ(read[1].score, 1e-3);
  EXPECT_EQ(read[1].time_s, -1.0);
  EXPECT_LE(geometry::RotationDeviation(read[1].X_CO.rotation()), 1e-15);
  EXPECT_THAT(read[1].X_CO.rotation(),
              graspose::testing::IsNearRotation(Eigen::Matrix3d::Identity(), 1e-5));
}

TEST(BopResultsCsv, BadContentNamesTheLineAndField) {
  const std::string header = "scene_id,im_id,obj_id,score,R,t,time\n";
  const std::string R = "1 0 0 0 1 0 0 0 1";
  struct Case {
    std::string content;
    std::vector<std::string> expected;
  };
  const std::vector<Case> cases = {
      {"", {"empty", "header"}},
      {"\n\n", {"empty"}},
      {"scene_id,im_id,obj_id,score,R,t\n", {"line 1", "expected the header"}},
      {header + "1,2,3,0.5," + R + ",0 0 1\n", {"line 2", "expected 7 fields", "got 6"}},
      {header + "\n1,x,3,0.5," + R + ",0 0 1,-1\n", {"line 3", "\"im_id\"", "\"x\""}},
      {header + "1,2,3.5,0.5," + R + ",0 0 1,-1\n", {"line 2", "\"obj_id\"", "3.5"}},
      {header + "-1,2,3,0.5," + R + ",0 0 1,-1\n", {"line 2", "\"scene_id\"", "[0, 999999]"}},
      {header + "1,2,1000000,0.5," + R + ",0 0 1,-1\n", {"\"obj_id\"", "1000000"}},
      {header + "1,2,3,nan," + R + ",0 0 1,-1\n", {"\"score\"", "nan"}},
      {header + "1,2,3,inf," + R + ",0 0 1,-1\n", {"\"score\""}},
      {header + "1,2,3,1e999," + R + ",0 0 1,-1\n", {"\"score\""}},
      {header + "1,2,3,0.5,1 0 0 0 1 0 0 0,0 0 1,-1\n", {"\"R\"", "expected 9", "got 8"}},
      {header + "1,2,3,0.5,1 0 0 0 1 abc 0 0 1,0 0 1,-1\n", {"\"R\"", "entry 5", "abc"}},
      {header + "1,2,3,0.5,2 0 0 0 2 0 0 0 2,0 0 1,-1\n", {"line 2", "\"R\"", "not a rotation"}},
      {header + "1,2,3,0.5,1 0 0 0 1 0 0 0 -1,0 0 1,-1\n", {"\"R\"", "not a rotation", "negative"}},
      {header + "1,2,3,0.5,1.04 0 0 0 1.04 0 0 0 1.04,0 0 1,-1\n", {"\"R\"", "more than 0.1"}},
      {header + "1,2,3,0.5," + R + ",0 1,-1\n", {"\"t\"", "expected 3"}},
      {header + "1,2,3,0.5," + R + ",0 0 1,-2\n", {"\"time\"", "-1"}},
      {header + "1,2,3,0.5,\"" + R + ",0 0 1,-1\n", {"line 2", "closing quote"}},
      {header + "1,2,3,0.5,\"" + R + "\"x,0 0 1,-1\n", {"line 2", "after its closing quote"}},
  };
  graspose::testing::TempDir dir;
  for (size_t i = 0; i < cases.size(); ++i) {
    SCOPED_TRACE("case " + std::to_string(i) + ": " + cases[i].content);
    const fs::path path = dir / ("bad" + std::to_string(i) + ".csv");
    WriteFileAtomically(path, cases[i].content);
    const std::string message =
        graspose::testing::MessageOf<std::invalid_argument>([&] { ReadBopResultsCsv(path); });
    EXPECT_THAT(message, HasSubstr(path.string()));
    for (const std::string& part : cases[i].expected) EXPECT_THAT(message, HasSubstr(part));
  }
  EXPECT_THROW(ReadBopResultsCsv(dir / "missing.csv"), std::runtime_error);
}

TEST(BopResultsCsv, WriteRejectsBadValuesAndLeavesNoFile) {
  graspose::testing::TempDir dir;
  const auto message = [&](auto change) {
    std::vector<PosePrediction> predictions = {Predict(0, At(0, 0, 1)), Predict(1, At(0, 0, 1))};
    change(predictions[1]);
    return graspose::testing::MessageOf<std::invalid_argument>(
        [&] { WriteBopResultsCsv(dir / "results.csv", predictions); });
  };
  EXPECT_THAT(message([](PosePrediction& p) { p.scene_id = -1; }),
              AllOf(HasSubstr("line 3"), HasSubstr("\"scene_id\"")));
  EXPECT_THAT(message([](PosePrediction& p) { p.im_id = kBopMaxId + 1; }), HasSubstr("\"im_id\""));
  EXPECT_THAT(message([](PosePrediction& p) { p.score = std::nan(""); }), HasSubstr("\"score\""));
  EXPECT_THAT(message([](PosePrediction& p) { p.time_s = -0.5; }), HasSubstr("\"time\""));
  EXPECT_THAT(
      message([](PosePrediction& p) { p.time_s = std::numeric_limits<double>::infinity(); }),
      HasSubstr("\"time\""));
  EXPECT_TRUE(graspose::testing::FileNames(dir.path()).empty());
}

// ----- reports -----

}  // namespace
}  // namespace graspose::io
