// Training, resuming and estimating with the APE network on a tiny synthetic dataset.
#include "graspose/rigid/ape/ape_train.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <Eigen/LU>
#include <filesystem>
#include <fstream>
#include <opencv2/imgproc.hpp>

#include "graspose/core/process.h"
#include "graspose/geometry/rotation.h"
#include "graspose/io/bop_dataset.h"
#include "graspose/io/image_io.h"
#include "graspose/io/json_config.h"
#include "graspose/learn/checkpoint.h"
#include "graspose/learn/metrics_log.h"
#include "graspose/learn/trainer.h"
#include "graspose/rigid/ape/ape_data.h"
#include "graspose/rigid/ape/ape_estimator.h"
#include "graspose/rigid/ape/ape_network.h"
#include "support/common/error_messages.h"
#include "support/common/temp_dir.h"
#include "support/rigid/ape_synthetic.h"

namespace graspose::rigid {
namespace {

namespace fs = std::filesystem;
using testing::MessageOf;
using testing::SyntheticApeCamera;
using testing::SyntheticApeObject;
using testing::TempDir;
using testing::TinyApeTrainConfig;

// Every parameter and buffer of the model folder `dir`, by name.
std::map<std::string, torch::Tensor> Weights(const fs::path& dir, const ApeNetworkConfig& config) {
  ApeNetwork network(config);
  learn::LoadCheckpoint(dir, *network, nullptr);
  std::map<std::string, torch::Tensor> out;
  for (const auto& item : network->named_parameters()) out[item.key()] = item.value().clone();
  for (const auto& item : network->named_buffers()) out[item.key()] = item.value().clone();
  return out;
}

using ApeTrainTest = testing::SyntheticApeSplitTest;

TEST(DefaultTrainingThreads, TorchGetsTheCoresTheLoaderLeavesAndAtLeastOne) {
  EXPECT_EQ(DefaultTrainingThreads(2, 2), 1);
  EXPECT_EQ(DefaultTrainingThreads(2, 1), 1);
  EXPECT_EQ(DefaultTrainingThreads(16, 2), 14);
  EXPECT_EQ(DefaultTrainingThreads(4, 0), 4);
  EXPECT_EQ(DefaultTrainingThreads(1, 2), 1);
}

TEST_F(ApeTrainTest, WritesTheModelFolderAndTheModelEstimatesPoses) {
  TempDir out;
  const ApeTrainConfig config = TinyApeTrainConfig(6);
  const ApeTrainSummary summary =
      TrainApe({Split()}, SyntheticApeObject(), config, out / "m", testing::QuietProgress());
  EXPECT_EQ(summary.steps, 6);
  EXPECT_EQ(summary.stop_reason, "completed");
  EXPECT_EQ(summary.train_images + summary.val_images, 16);
  EXPECT_EQ(summary.val_images, 4);
  for (const char* file :
       {kApeTrainConfigFile, kApeMetricsFile, kApeCurveFile, kApeSummaryFile, "object.json"}) {
    EXPECT_TRUE(fs::exists(out / "m" / file)) << file;
  }
  EXPECT_TRUE(learn::CheckpointExists(out / "m" / kApeModelDir));
  EXPECT_TRUE(learn::CheckpointExists(out / "m" / kApeCheckpointDir));
  const std::vector<learn::MetricsEntry> log = learn::ReadMetricsLog(out / "m" / kApeMetricsFile);
  ASSERT_FALSE(log.empty());
  EXPECT_EQ(log.back().step, 6);
  bool has_val = false, has_times = false;
  for (const learn::MetricsEntry& entry : log) {
    has_val |= entry.values.count("val_loss") > 0;
    if (entry.values.count("loss") == 0) continue;
    // A training entry says where a step's time went; the parts are seconds per step.
    for (const char* part : {"time_data_s", "time_forward_s", "time_backward_s"}) {
      ASSERT_EQ(entry.values.count(part), 1u) << part;
      EXPECT_GE(entry.values.at(part), 0.0) << part;
    }
    EXPECT_GT(entry.values.at("time_forward_s") + entry.values.at("time_backward_s"), 0.0);
    has_times = true;
  }
  EXPECT_TRUE(has_val);
  EXPECT_TRUE(has_times);

  ApeEstimator estimator(out / "m", "cpu");
  EXPECT_EQ(estimator.object().name, "block");
  const io::BopScene scene = io::ReadBopScene(Split() / "000000");
  const cv::Mat image = io::ReadColorImage(*scene.FindColorImage(0));
  const camera::PinholeCamera camera(SyntheticApeCamera());
  const std::vector<io::PoseEstimate> poses = estimator.Estimate(image, camera);
  for (const io::PoseEstimate& pose : poses) {
    EXPECT_EQ(pose.obj_id, 1);
    EXPECT_TRUE(pose.X_CO.translation().allFinite());
    EXPECT_GT(pose.X_CO.translation().z(), 0.0);
    EXPECT_NEAR(pose.X_CO.rotation().determinant(), 1.0, 1e-9);
  }
}

TEST_F(ApeTrainTest, AnInterruptedRunResumesExactly) {
  TempDir out;
  const ApeTrainConfig config = TinyApeTrainConfig(6);
  TrainApe({Split()}, SyntheticApeObject(), config, out / "straight", testing::QuietProgress());

  core::RequestInterrupt();  // Stops after the first step, writing the checkpoint.
  const ApeTrainSummary first =
      TrainApe({Split()}, SyntheticApeObject(), config, out / "resumed", testing::QuietProgress());
  core::ClearInterrupt();
  EXPECT_EQ(first.stop_reason, "interrupted");
  EXPECT_EQ(first.steps, 1);
  const ApeTrainSummary second =
      TrainApe({Split()}, SyntheticApeObject(), config, out / "resumed", testing::QuietProgress());
  EXPECT_TRUE(second.resumed);
  EXPECT_EQ(second.steps, 6);
  EXPECT_EQ(second.steps_this_run, 5);

  const auto a = Weights(out / "straight" / kApeCheckpointDir, config.network);
  const auto b = Weights(out / "resumed" / kApeCheckpointDir, config.network);
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [name, tensor] : a) {
    ASSERT_TRUE(b.count(name)) << name;
    EXPECT_TRUE(torch::equal(tensor, b.at(name))) << name << " differs after resuming";
  }
  // The resumed log has each step once.
  const auto log = learn::ReadMetricsLog(out / "resumed" / kApeMetricsFile);
  int64_t previous = -1;
  for (const learn::MetricsEntry& entry : log) {
    EXPECT_GE(entry.step, previous);
    previous = entry.step;
  }
}

TEST_F(ApeTrainTest, RefusesToResumeWithAnotherConfig) {
  TempDir out;
  TrainApe({Split()}, SyntheticApeObject(), TinyApeTrainConfig(2), out / "m",
           testing::QuietProgress());
  ApeTrainConfig other = TinyApeTrainConfig(2);
  other.batch_size = 3;
  const std::string message = MessageOf<std::invalid_argument>([&] {
    TrainApe({Split()}, SyntheticApeObject(), other, out / "m", testing::QuietProgress());
  });
  EXPECT_NE(message.find("batch_size: 4 then, now 3"), std::string::npos) << message;
  // Threads and loader workers may change.
  ApeTrainConfig more_workers = TinyApeTrainConfig(2);
  more_workers.loader_workers = 0;
  EXPECT_NO_THROW(
      TrainApe({Split()}, SyntheticApeObject(), more_workers, out / "m", testing::QuietProgress()));
}

TEST_F(ApeTrainTest, RefusesAFolderThatIsNotATrainingOutput) {
  TempDir out;
  fs::create_directories(out / "m");
  std::ofstream(out / "m" / "notes.txt") << "mine";
  const std::string message = MessageOf<std::invalid_argument>([&] {
    TrainApe({Split()}, SyntheticApeObject(), TinyApeTrainConfig(2), out / "m",
             testing::QuietProgress());
  });
  EXPECT_NE(message.find("it is not a training run"), std::string::npos) << message;
}

TEST_F(ApeTrainTest, AnEmptyDatasetIsAClearError) {
  TempDir out;
  ObjectConfig other = SyntheticApeObject();
  other.obj_id = 5;
  const std::string message = MessageOf<std::invalid_argument>([&] {
    TrainApe({Split()}, other, TinyApeTrainConfig(2), out / "m", testing::QuietProgress());
  });
  EXPECT_NE(message.find("no labelled images"), std::string::npos) << message;
  EXPECT_NE(message.find("obj_id 5"), std::string::npos) << message;
}

TEST_F(ApeTrainTest, ANonFiniteLossStopsAndKeepsTheLastGoodCheckpoint) {
  TempDir out;
  ApeTrainConfig config = TinyApeTrainConfig(40);
  config.checkpoint_every = 1;
  config.schedule.base_learning_rate = 1e12;
  config.schedule.min_learning_rate = 1e12;
  config.schedule.warmup_steps = 0;
  std::string message;
  try {
    TrainApe({Split()}, SyntheticApeObject(), config, out / "m", testing::QuietProgress());
  } catch (const learn::NonFiniteLossError& error) {
    message = error.what();
  }
  ASSERT_FALSE(message.empty()) << "a learning rate of 1e12 should make the loss non-finite";
  EXPECT_NE(message.find("at step"), std::string::npos) << message;
  EXPECT_NE(message.find(kApeCheckpointDir), std::string::npos) << message;
  ApeNetwork network(config.network);
  EXPECT_NO_THROW(learn::LoadCheckpoint(out / "m" / kApeCheckpointDir, *network, nullptr));
}

}  // namespace
}  // namespace graspose::rigid
