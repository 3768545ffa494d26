// Filming a cloth dataset (cloth_dataset.h): the folder's files and JSON, labels that agree
// with the exact ones, a resumed run equal to one run, the built-in cloths, bad configs.
#include "graspose/cloth/dataset/cloth_dataset.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "graspose/io/atomic_file.h"
#include "graspose/io/json_config.h"
#include "support/common/error_messages.h"
#include "support/common/temp_dir.h"

namespace graspose::cloth {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using testing::MessageOf;
using testing::TempDir;

core::ProgressOptions Quiet() {
  core::ProgressOptions options;
  options.quiet = true;
  return options;
}

// Two short rounds of two frames of the small cloth D at a quarter of the Kinect's size.
ClothDatasetConfig TinyConfig() {
  ClothDatasetConfig config;
  config.world.cloth = BuiltinCloth("D");
  config.world.image_width_px = 128;
  config.world.image_height_px = 106;
  config.world.focal_px = 91.25;
  config.rounds = 2;
  config.frames_per_turn = 2;
  config.settle_s = 0.1;
  config.initial_settle_s = 1.0;
  config.edges.min_component_px = 10;
  config.hem.label_radius_px = 1;
  config.exact.thick_px = 3;
  return config;
}

TEST(GenerateClothDataset, WritesFramesLabelsAndTheDatasetJson) {
  TempDir dir;
  const ClothDatasetSummary summary = GenerateClothDataset(TinyConfig(), dir / "d", Quiet());
  EXPECT_EQ(summary.rounds, 2);
  EXPECT_EQ(summary.frames + summary.skipped_frames, 4);
  EXPECT_GE(summary.frames, 3);
  const nlohmann::json dataset = io::ReadJsonFile(dir / "d" / "cloth_dataset.json");
  EXPECT_EQ(dataset.at("format"), "graspose_cloth_dataset_v1");
  ASSERT_EQ(dataset.at("frames").size(), static_cast<size_t>(summary.frames));
  const nlohmann::json& frame = dataset.at("frames")[0];
  EXPECT_EQ(frame.at("corners_C").size(), 4u);
  EXPECT_GT(frame.at("z_ee_m").get<double>(), 0.8);
  const cv::Mat depth =
      cv::imread((dir / "d" / "frames" / "000000_depth.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(depth.type(), CV_16UC1);
  EXPECT_EQ(depth.size(), cv::Size(128, 106));
  const cv::Mat labels =
      cv::imread((dir / "d" / "frames" / "000000_labels.png").string(), cv::IMREAD_UNCHANGED);
  double max_label = 0;
  cv::minMaxLoc(labels, nullptr, &max_label);
  EXPECT_EQ(max_label, kLabelPhysical);
  EXPECT_GT(cv::countNonZero(labels == kLabelFold) + cv::countNonZero(labels == kLabelPhysical),
            20);
  // The painted hem's labels agree with the simulator's border (measured ~0.9 at full size).
  EXPECT_GT(summary.mean_label_iou, 0.5);
}

TEST(GenerateClothDataset, AResumedRunEqualsOneRun) {
  TempDir dir;
  GenerateClothDataset(TinyConfig(), dir / "one", Quiet());
  GenerateClothDataset(TinyConfig(), dir / "two", Quiet());
  // Cut the second run back to its first round, as an interrupted run leaves it.
  nlohmann::json dataset = io::ReadJsonFile(dir / "two" / "cloth_dataset.json");
  nlohmann::json frames = nlohmann::json::array();
  for (const auto& frame : dataset["frames"]) {
    if (frame.at("round") == 0) frames.push_back(frame);
  }
  dataset["frames"] = frames;
  dataset["rounds"].erase(1);
  io::WriteJsonFile(dir / "two" / "cloth_dataset.json", dataset);
  const ClothDatasetSummary resumed = GenerateClothDataset(TinyConfig(), dir / "two", Quiet());
  EXPECT_EQ(resumed.frames_this_run, resumed.frames - static_cast<int>(frames.size()));
  EXPECT_EQ(io::ReadFileToString(dir / "one" / "cloth_dataset.json"),
            io::ReadFileToString(dir / "two" / "cloth_dataset.json"));
  for (const auto& entry : fs::directory_iterator(dir / "one" / "frames")) {
    EXPECT_EQ(io::ReadFileToString(entry.path()),
              io::ReadFileToString(dir / "two" / "frames" / entry.path().filename()))
        << entry.path().filename();
  }
  ClothDatasetConfig other = TinyConfig();
  other.seed = 9;
  EXPECT_THAT(
      MessageOf<std::invalid_argument>([&] { GenerateClothDataset(other, dir / "two", Quiet()); }),
      HasSubstr("seed: 1 then, now 9"));
}

TEST(BuiltinCloth, GivesTheFiveCloths) {
  for (const std::string& name : BuiltinClothNames())
    EXPECT_NO_THROW(BuiltinCloth(name).ValidateOrThrow());
  EXPECT_GT(BuiltinCloth("C").width_m, BuiltinCloth("training").width_m);
  EXPECT_LT(BuiltinCloth("B").width_m, BuiltinCloth("training").width_m);
  EXPECT_THAT(MessageOf<std::invalid_argument>([] { BuiltinCloth("E"); }),
              HasSubstr("\"training\", \"A\", \"B\", \"C\", \"D\""));
}

}  // namespace
}  // namespace graspose::cloth
