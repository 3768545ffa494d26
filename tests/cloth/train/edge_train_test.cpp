// Training and scoring the edge detectors (edge_train.h, edge_eval.h) on a small synthetic
// dataset folder: flat cloths of several sizes with a fold's step, whose silhouettes are the
// physical edges. The detectors learn it, an interrupted run resumes exactly, the model folder
// loads, and the evaluation counts what it should.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "graspose/cloth/dataset/cloth_dataset.h"
#include "graspose/cloth/train/edge_data.h"
#include "graspose/cloth/train/edge_eval.h"
#include "graspose/cloth/train/edge_train.h"
#include "graspose/core/process.h"
#include "graspose/io/image_io.h"
#include "graspose/io/json_config.h"
#include "graspose/learn/checkpoint.h"
#include "graspose/learn/metrics_log.h"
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

constexpr int kWidth = 256;
constexpr int kHeight = 212;
constexpr double kFocal = 182.5;

// A dataset folder of `rounds` x 3 frames: a flat cloth (its size and depth vary with the
// frame) before a wall, with a 4 cm step down it (a fold). Physical: edges on the silhouette.
void WriteSyntheticDataset(const fs::path& dir, int rounds, const DepthEdgeConfig& edges_config) {
  nlohmann::json frames = nlohmann::json::array();
  nlohmann::json round_list = nlohmann::json::array();
  int id = 0;
  for (int round = 0; round < rounds; ++round) {
    round_list.push_back({{"round", round}});
    for (int k = 0; k < 3; ++k, ++id) {
      const double z = 0.9 + 0.05 * k + 0.02 * round;
      const double w_m = 0.25 + 0.03 * ((round + k) % 3);
      const double h_m = 0.35 + 0.02 * k;
      cv::Mat depth(kHeight, kWidth, CV_32FC1, cv::Scalar(2.5f));
      const int w = static_cast<int>(std::lround(w_m * kFocal / z));
      const int h = static_cast<int>(std::lround(h_m * kFocal / z));
      const cv::Rect cloth(kWidth / 2 - w / 2 + 5 * k - 5, kHeight / 2 - h / 2, w, h);
      depth(cloth).setTo(z);
      const int step = cloth.x + w / 3 + 3 * round % (w / 3);
      depth(cv::Rect(step, cloth.y, cloth.x + w - step, h)).setTo(z + 0.04);
      const DepthEdges edges = ExtractDepthEdges(depth, z, edges_config);
      cv::Mat labels = cv::Mat::zeros(depth.size(), CV_8UC1);
      for (const cv::Point& p : edges.pixels) {
        bool silhouette = false;
        for (int dy = -2; dy <= 2; ++dy) {
          for (int dx = -2; dx <= 2; ++dx) {
            const cv::Point q(p.x + dx, p.y + dy);
            silhouette |= !cloth.contains(q);
          }
        }
        labels.at<uint8_t>(p) = silhouette ? kLabelPhysical : kLabelFold;
      }
      char name[32];
      std::snprintf(name, sizeof(name), "%06d", id);
      io::WriteDepthImage(dir / "frames" / (std::string(name) + "_depth.png"), depth);
      io::WriteImage(dir / "frames" / (std::string(name) + "_labels.png"), labels);
      io::WriteImage(dir / "frames" / (std::string(name) + "_exact.png"), labels);
      frames.push_back({{"id", id}, {"round", round}, {"angle_deg", 120.0 * k}, {"z_ee_m", z}});
    }
  }
  const nlohmann::json dataset = {{"format", "graspose_cloth_dataset_v1"},
                                  {"config", {{"world", {{"cloth", {{"name", "synthetic"}}}}}}},
                                  {"camera",
                                   {{"width", kWidth},
                                    {"height", kHeight},
                                    {"fx", kFocal},
                                    {"fy", kFocal},
                                    {"cx", kWidth / 2.0 - 0.5},
                                    {"cy", kHeight / 2.0 - 0.5}}},
                                  {"rounds", round_list},
                                  {"frames", frames}};
  io::WriteJsonFile(dir / "cloth_dataset.json", dataset);
}

EdgeTrainConfig TinyConfig() {
  EdgeTrainConfig config;
  config.model.edges.min_component_px = 10;
  config.model.input.local_px_per_m = kFocal;
  config.model.input.global_px_per_m = kFocal / 2;
  config.model.input.global_width_px = 64;
  config.model.input.global_height_px = 64;
  config.model.global_net.base_channels = 8;
  config.local.steps = 40;
  config.local.batch_size = 32;
  config.local.schedule.warmup_steps = 0;
  config.local.eval_every = 20;
  config.local.checkpoint_every = 20;
  config.global.steps = 6;
  config.global.batch_size = 2;
  config.global.schedule.warmup_steps = 0;
  config.global.eval_every = 3;
  config.global.checkpoint_every = 3;
  config.val_fraction = 0.25;
  config.val_patches = 256;
  config.threads = 1;
  return config;
}

class EdgeTrainTest : public ::testing::Test {
 protected:
  void SetUp() override { WriteSyntheticDataset(data(), 4, TinyConfig().model.edges); }
  fs::path data() const { return dir_ / "data"; }
  TempDir dir_;
};

TEST_F(EdgeTrainTest, ReadsTheDatasetFolder) {
  const ClothDatasetIndex index = ReadClothDataset(data());
  EXPECT_EQ(index.cloth, "synthetic");
  EXPECT_EQ(index.rounds, 4);
  ASSERT_EQ(index.frames.size(), 12u);
  EXPECT_EQ(index.intrinsics.width_px, kWidth);
  EXPECT_EQ(index.frames[4].round, 1);
  EXPECT_TRUE(fs::exists(index.frames[4].labels));
  EXPECT_THAT(MessageOf<std::runtime_error>([&] { ReadClothDataset(dir_ / "nothing"); }),
              HasSubstr("cloth_dataset.json is missing"));
}

TEST_F(EdgeTrainTest, LearnsTheSyntheticEdgesAndWritesAModel) {
  const fs::path out = dir_ / "run";
  const EdgeTrainSummary summary = TrainEdgeDetectors({data()}, TinyConfig(), out, Quiet());
  EXPECT_EQ(summary.train_frames, 9);
  EXPECT_EQ(summary.val_frames, 3);
  EXPECT_EQ(summary.local.steps, 40);
  EXPECT_EQ(summary.global.steps, 6);
  EXPECT_FALSE(summary.interrupted);
  // Silhouettes against a fold's step: the local detector separates them within 40 steps
  // (measured 0.97).
  EXPECT_GT(summary.local.best_accuracy, 0.85);
  EXPECT_GT(summary.fused_accuracy, 0.6);
  for (const char* file :
       {"model/edge_model.json", "model/local/manifest.json", "model/global/manifest.json",
        "local_curve.png", "global_curve.png", "local_accuracy.png", "edge_train_summary.json",
        "edge_train_config.json"}) {
    EXPECT_TRUE(fs::exists(out / file)) << file;
  }

  const EdgeClassifier model = EdgeClassifier::Load(out / "model");
  EdgeEvalOptions options;
  options.threads = 1;
  const std::vector<EdgeDatasetEval> evals = EvaluateEdgeModel(model, {data()}, options, Quiet());
  ASSERT_EQ(evals.size(), 1u);
  EXPECT_EQ(evals[0].frames, 12);
  EXPECT_DOUBLE_EQ(evals[0].label_agreement, 1.0);
  EXPECT_DOUBLE_EQ(evals[0].fused.colour, evals[0].fused.exact);
  EXPECT_GT(evals[0].local.exact, 0.85);
  EXPECT_GT(evals[0].silhouette_share, 0.3);
  EXPECT_LT(evals[0].silhouette_share, 1.0);
  EXPECT_THAT(EdgeEvalTable(evals), HasSubstr("| synthetic | 12 |"));
  EXPECT_FALSE(evals[0].examples.empty());
}

TEST_F(EdgeTrainTest, AnInterruptedRunResumesExactly) {
  const EdgeTrainConfig config = TinyConfig();
  TrainEdgeDetectors({data()}, config, dir_ / "straight", Quiet());
  core::RequestInterrupt();  // Stops after the first local step, writing the checkpoint.
  const EdgeTrainSummary first = TrainEdgeDetectors({data()}, config, dir_ / "resumed", Quiet());
  core::ClearInterrupt();
  EXPECT_TRUE(first.interrupted);
  EXPECT_EQ(first.local.steps, 1);
  const EdgeTrainSummary second = TrainEdgeDetectors({data()}, config, dir_ / "resumed", Quiet());
  EXPECT_TRUE(second.resumed);
  EXPECT_EQ(second.local.steps_this_run, 39);
  EXPECT_EQ(second.global.steps, 6);
  // The same weights, and the same losses after the resumed step's log window (the line at
  // step 10 averages steps 2-10 in the resumed log, as step 1 ran before the interrupt).
  LocalEdgeNet local_a, local_b;
  learn::LoadCheckpoint(dir_ / "straight" / "local_checkpoint", *local_a, nullptr);
  learn::LoadCheckpoint(dir_ / "resumed" / "local_checkpoint", *local_b, nullptr);
  GlobalEdgeNet global_a(config.model.global_net), global_b(config.model.global_net);
  learn::LoadCheckpoint(dir_ / "straight" / "global_checkpoint", *global_a, nullptr);
  learn::LoadCheckpoint(dir_ / "resumed" / "global_checkpoint", *global_b, nullptr);
  for (const auto& [a, b] :
       {std::pair<torch::nn::Module*, torch::nn::Module*>{local_a.get(), local_b.get()},
        {global_a.get(), global_b.get()}}) {
    const auto pa = a->named_parameters();
    const auto pb = b->named_parameters();
    for (const auto& item : pa)
      EXPECT_TRUE(torch::equal(item.value(), pb[item.key()])) << item.key();
  }
  for (const char* name : {"local", "global"}) {
    const auto a =
        learn::ReadMetricsLog(dir_ / "straight" / (std::string(name) + "_metrics.jsonl"));
    const auto b = learn::ReadMetricsLog(dir_ / "resumed" / (std::string(name) + "_metrics.jsonl"));
    ASSERT_EQ(a.size(), b.size()) << name;
    for (size_t i = 0; i < a.size(); ++i) {
      if (a[i].step <= 10 && std::string(name) == "local") continue;
      for (const auto& [key, value] : a[i].values) {
        if (key.rfind("time_", 0) == 0) continue;
        EXPECT_DOUBLE_EQ(value, b[i].values.at(key)) << name << " step " << a[i].step << " " << key;
      }
    }
  }
}

TEST_F(EdgeTrainTest, RefusesBadConfigsAndTooFewRounds) {
  EdgeTrainConfig config = TinyConfig();
  config.lambda = 2.0;
  EXPECT_THAT(MessageOf<std::invalid_argument>(
                  [&] { TrainEdgeDetectors({data()}, config, dir_ / "bad", Quiet()); }),
              HasSubstr("lambda (2) must be in [0, 1]"));
  WriteSyntheticDataset(dir_ / "one", 1, TinyConfig().model.edges);
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] {
                TrainEdgeDetectors({dir_ / "one"}, TinyConfig(), dir_ / "bad2", Quiet());
              }),
              HasSubstr("has 1 round; at least 2 are needed"));
}

}  // namespace
}  // namespace graspose::cloth
