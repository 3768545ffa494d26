// Model folders (and the optimizer helpers of trainer.h, which need a torch optimizer).
#include "graspose/learn/checkpoint.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <torch/optim/adam.h>
#include <torch/optim/sgd.h>
#include <torch/serialize.h>

#include <filesystem>
#include <regex>
#include <stdexcept>
#include <string>
#include <vector>

#include "graspose/core/process.h"
#include "graspose/io/atomic_file.h"
#include "graspose/io/json_config.h"
#include "graspose/learn/hourglass.h"
#include "graspose/learn/resnet.h"
#include "graspose/learn/torch_setup.h"
#include "graspose/learn/trainer.h"
#include "support/common/learn_test_util.h"
#include "support/common/temp_dir.h"

namespace graspose::learn {
namespace {

namespace fs = std::filesystem;
using graspose::testing::FileNames;
using graspose::testing::LearnMessageOf;
using graspose::testing::TempDir;
using ::testing::AllOf;
using ::testing::HasSubstr;

ResNetConfig SmallConfig(int num_outputs = 9) {
  ResNetConfig config;
  config.depth = 18;
  config.base_width = 4;
  config.num_outputs = num_outputs;
  return config;
}

// A few Adam steps on a fixed batch, so that weights, batch-norm statistics and the optimizer's
// moments all differ from their initial values.
void Train(ResNet& net, torch::optim::Optimizer& optimizer, const torch::Tensor& images,
           int steps) {
  net->train();
  for (int i = 0; i < steps; ++i) {
    optimizer.zero_grad();
    net->forward(images).pow(2).mean().backward();
    optimizer.step();
  }
}

CheckpointManifest ExampleManifest(const ResNetConfig& config, int64_t step) {
  CheckpointManifest manifest;
  manifest.model = "test_resnet";
  manifest.config = ToJson(config);
  manifest.seed = 17;
  manifest.step = step;
  manifest.epoch = 2;
  manifest.dataset_fingerprint = "sha256:abc";
  manifest.metrics = {{"val_loss", 0.25}};
  return manifest;
}

std::vector<torch::Tensor> Snapshot(const torch::nn::Module& module) {
  std::vector<torch::Tensor> tensors;
  for (const torch::Tensor& p : module.parameters()) tensors.push_back(p.detach().clone());
  for (const torch::Tensor& b : module.buffers()) tensors.push_back(b.detach().clone());
  return tensors;
}

bool SameTensors(const std::vector<torch::Tensor>& a, const std::vector<torch::Tensor>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (!torch::equal(a[i], b[i])) return false;
  }
  return true;
}

class CheckpointTest : public ::testing::Test {
 protected:
  void SetUp() override {
    SeedTorch(1);
    images_ = torch::randn({4, 3, 16, 16});
  }
  TempDir temp_;
  torch::Tensor images_;
};

TEST_F(CheckpointTest, SaveThenLoadGivesIdenticalOutputs) {
  SeedTorch(2);
  ResNet net(SmallConfig());
  torch::optim::Adam optimizer(net->parameters(), torch::optim::AdamOptions(1e-2));
  Train(net, optimizer, images_, 3);
  const fs::path dir = temp_ / "model";
  SaveCheckpoint(dir, *net, &optimizer, ExampleManifest(net->config(), 3));
  EXPECT_TRUE(fs::is_regular_file(dir / "model.pt"));
  EXPECT_TRUE(fs::is_regular_file(dir / "optimizer.pt"));
  EXPECT_TRUE(fs::is_regular_file(dir / "manifest.json"));

  SeedTorch(3);  // A different initialisation, overwritten by the load.
  ResNet loaded(ResNetConfigFromJson(ReadCheckpointManifest(dir).config, "manifest"));
  ASSERT_FALSE(SameTensors(Snapshot(*net), Snapshot(*loaded)));
  LoadCheckpoint(dir, *loaded, nullptr);
  EXPECT_TRUE(SameTensors(Snapshot(*net), Snapshot(*loaded)));
  net->eval();
  loaded->eval();
  torch::NoGradGuard no_grad;
  EXPECT_TRUE(torch::equal(net->forward(images_), loaded->forward(images_)));
}

TEST_F(CheckpointTest, RestoredOptimizerTakesTheSameNextStep) {
  SeedTorch(4);
  ResNet net(SmallConfig());
  torch::optim::Adam optimizer(net->parameters(), torch::optim::AdamOptions(1e-2));
  Train(net, optimizer, images_, 3);
  const fs::path dir = temp_ / "model";
  SaveCheckpoint(dir, *net, &optimizer, ExampleManifest(net->config(), 3));
  Train(net, optimizer, images_, 1);  // The step the resumed run must reproduce.

  ResNet resumed(SmallConfig());
  torch::optim::Adam resumed_optimizer(resumed->parameters(), torch::optim::AdamOptions(1e-2));
  LoadCheckpoint(dir, *resumed, &resumed_optimizer);
  Train(resumed, resumed_optimizer, images_, 1);
  EXPECT_TRUE(SameTensors(Snapshot(*net), Snapshot(*resumed)));

  // Without the optimizer state (fresh Adam moments) the step differs: the check above is real.
  ResNet fresh(SmallConfig());
  torch::optim::Adam fresh_optimizer(fresh->parameters(), torch::optim::AdamOptions(1e-2));
  LoadCheckpoint(dir, *fresh, nullptr);
  Train(fresh, fresh_optimizer, images_, 1);
  EXPECT_FALSE(SameTensors(Snapshot(*net), Snapshot(*fresh)));
}

TEST_F(CheckpointTest, NamedOptimizersAndExtraFilesRoundTripAndResumeExactly) {
  SeedTorch(5);
  ResNet net(SmallConfig());
  std::vector<torch::Tensor> first, second;
  for (const auto& item : net->named_parameters()) {
    (item.key().rfind("fc", 0) == 0 ? second : first).push_back(item.value());
  }
  torch::optim::Adam body(first, torch::optim::AdamOptions(1e-2));
  torch::optim::Adam head(second, torch::optim::AdamOptions(3e-2));
  const auto train_both = [&](ResNet& module, torch::optim::Adam& a, torch::optim::Adam& b) {
    a.zero_grad();
    b.zero_grad();
    module->forward(images_).pow(2).mean().backward();
    a.step();
    b.step();
  };
  train_both(net, body, head);
  const fs::path dir = temp_ / "model";
  const CheckpointManifest written = SaveCheckpoint(
      dir, *net, NamedOptimizers{{"body", &body}, {"head", &head}},
      ExtraFiles{{"state.json", "{\"step\": 1}"}, {"replay.bin", std::string("\0\1", 2)}},
      ExampleManifest(net->config(), 1));
  EXPECT_EQ(written.optimizers, (std::vector<std::string>{"body", "head"}));
  EXPECT_EQ(written.files, (std::vector<std::string>{"replay.bin", "state.json"}));
  EXPECT_EQ(FileNames(dir),
            (std::vector<std::string>{"manifest.json", "model.pt", "optimizer_body.pt",
                                      "optimizer_head.pt", "replay.bin", "state.json"}));
  EXPECT_EQ(ReadCheckpointFile(dir, "replay.bin"), std::string("\0\1", 2));
  train_both(net, body, head);  // the step a resumed run must repeat

  SeedTorch(6);
  ResNet resumed(SmallConfig());
  std::vector<torch::Tensor> resumed_first, resumed_second;
  for (const auto& item : resumed->named_parameters()) {
    (item.key().rfind("fc", 0) == 0 ? resumed_second : resumed_first).push_back(item.value());
  }
  torch::optim::Adam resumed_body(resumed_first, torch::optim::AdamOptions(1e-2));
  torch::optim::Adam resumed_head(resumed_second, torch::optim::AdamOptions(3e-2));
  LoadCheckpoint(dir, *resumed,
                 MutableNamedOptimizers{{"body", &resumed_body}, {"head", &resumed_head}});
  train_both(resumed, resumed_body, resumed_head);
  EXPECT_TRUE(SameTensors(Snapshot(*net), Snapshot(*resumed)));

  // Resaving over it works (its extra files are its own); unknown names are refused.
  SaveCheckpoint(dir, *net, NamedOptimizers{{"body", &body}}, ExtraFiles{},
                 ExampleManifest(net->config(), 2));
  EXPECT_EQ(FileNames(dir),
            (std::vector<std::string>{"manifest.json", "model.pt", "optimizer_body.pt"}));
  EXPECT_THAT(LearnMessageOf<std::runtime_error>([&] {
                LoadCheckpoint(dir, *resumed, MutableNamedOptimizers{{"head", &resumed_head}});
              }),
              HasSubstr("has no optimizer \"head\""));
  EXPECT_THAT(LearnMessageOf<std::runtime_error>([&] { ReadCheckpointFile(dir, "state.json"); }),
              HasSubstr("has no file \"state.json\""));
  EXPECT_THROW(SaveCheckpoint(dir, *net, NamedOptimizers{}, ExtraFiles{{"model.pt", ""}},
                              ExampleManifest(net->config(), 2)),
               std::invalid_argument);
}

TEST_F(CheckpointTest, WeightsFileIsTorchsOwnModuleFormat) {
  SeedTorch(7);
  ResNet net(SmallConfig());
  const fs::path dir = temp_ / "model";
  SaveCheckpoint(dir, *net, nullptr, ExampleManifest(net->config(), 1));
  SeedTorch(8);
  ResNet loaded(SmallConfig());
  torch::load(loaded, (dir / "model.pt").string());
  EXPECT_TRUE(SameTensors(Snapshot(*net), Snapshot(*loaded)));
}

TEST_F(CheckpointTest, ManifestRecordsEverything) {
  ResNet net(SmallConfig());
  const fs::path dir = temp_ / "model";
  const CheckpointManifest written =
      SaveCheckpoint(dir, *net, nullptr, ExampleManifest(net->config(), 120));
  const CheckpointManifest read = ReadCheckpointManifest(dir);
  EXPECT_EQ(ToJson(read), ToJson(written));
  EXPECT_EQ(read.format_version, kCheckpointFormatVersion);
  EXPECT_EQ(read.graspose_version, core::Version());
  EXPECT_EQ(read.model, "test_resnet");
  EXPECT_EQ(read.seed, 17u);
  EXPECT_EQ(read.step, 120);
  EXPECT_EQ(read.epoch, 2);
  EXPECT_EQ(read.dataset_fingerprint, "sha256:abc");
  EXPECT_EQ(read.metrics["val_loss"], 0.25);
  EXPECT_FALSE(read.has_optimizer);
  EXPECT_TRUE(std::regex_match(read.created_utc, std::regex(R"(\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ)")))
      << read.created_utc;
  EXPECT_EQ(ResNetConfigFromJson(read.config, "manifest").num_outputs, 9);
  EXPECT_FALSE(fs::exists(dir / "optimizer.pt"));
}

TEST_F(CheckpointTest, ResavingReplacesTheFolderAndLeavesNoTemporaries) {
  ResNet net(SmallConfig());
  torch::optim::Adam optimizer(net->parameters());
  const fs::path dir = temp_ / "model";
  SaveCheckpoint(dir, *net, &optimizer, ExampleManifest(net->config(), 1));
  SaveCheckpoint(dir, *net, nullptr, ExampleManifest(net->config(), 2));
  EXPECT_EQ(ReadCheckpointManifest(dir).step, 2);
  EXPECT_FALSE(fs::exists(dir / "optimizer.pt")) << "stale optimizer state of the first save";
  std::vector<std::string> names;
  for (const fs::directory_entry& entry : fs::directory_iterator(temp_.path())) {
    names.push_back(entry.path().filename().string());
  }
  EXPECT_EQ(names, std::vector<std::string>{"model"});
  EXPECT_TRUE(CheckpointExists(dir));
  EXPECT_FALSE(CheckpointExists(temp_ / "other"));
}

TEST_F(CheckpointTest, InterruptedSaveIsNamedOnLoadAndRepairedBySaving) {
  ResNet net(SmallConfig());
  const fs::path dir = temp_ / "model";
  SaveCheckpoint(dir, *net, nullptr, ExampleManifest(net->config(), 5));
  // A crash between "rename dir to dir.prev" and "rename the new folder to dir".
  fs::rename(dir, temp_ / "model.prev");
  EXPECT_THAT(
      LearnMessageOf<std::runtime_error>([&] { LoadCheckpoint(dir, *net, nullptr); }),
      AllOf(HasSubstr("does not exist"), HasSubstr("model.prev"), HasSubstr("interrupted save")));
  SaveCheckpoint(dir, *net, nullptr, ExampleManifest(net->config(), 6));
  EXPECT_EQ(LoadCheckpoint(dir, *net, nullptr).step, 6);
  EXPECT_FALSE(fs::exists(temp_ / "model.prev"));
}

TEST_F(CheckpointTest, MissingFolderAndFilesAreNamed) {
  ResNet net(SmallConfig());
  EXPECT_THAT(
      LearnMessageOf<std::runtime_error>([&] { LoadCheckpoint(temp_ / "nothing", *net, nullptr); }),
      AllOf(HasSubstr("nothing"), HasSubstr("does not exist")));
  fs::create_directories(temp_ / "empty");
  EXPECT_THAT(
      LearnMessageOf<std::runtime_error>([&] { LoadCheckpoint(temp_ / "empty", *net, nullptr); }),
      HasSubstr("has no manifest.json"));
  const fs::path dir = temp_ / "model";
  SaveCheckpoint(dir, *net, nullptr, ExampleManifest(net->config(), 1));
  torch::optim::Adam optimizer(net->parameters());
  EXPECT_THAT(LearnMessageOf<std::runtime_error>([&] { LoadCheckpoint(dir, *net, &optimizer); }),
              HasSubstr("saved without optimizer state"));
  fs::remove(dir / "model.pt");
  EXPECT_THAT(LearnMessageOf<std::runtime_error>([&] { LoadCheckpoint(dir, *net, nullptr); }),
              AllOf(HasSubstr("model"), HasSubstr("is missing model.pt")));
}

TEST_F(CheckpointTest, AnotherFormatVersionIsRejected) {
  ResNet net(SmallConfig());
  const fs::path dir = temp_ / "model";
  SaveCheckpoint(dir, *net, nullptr, ExampleManifest(net->config(), 1));
  nlohmann::json manifest = io::ReadJsonFile(dir / "manifest.json");
  manifest["format_version"] = 2;
  manifest["renamed_field"] = "format 2 may differ in anything";
  io::WriteJsonFile(dir / "manifest.json", manifest);
  const std::string expected =
      "model folder \"" + dir.string() + "\" was written by graspose format 2; this is format 1";
  EXPECT_EQ(LearnMessageOf<std::runtime_error>([&] { LoadCheckpoint(dir, *net, nullptr); }),
            expected);
}

TEST_F(CheckpointTest, ShapeMismatchNamesTheParameterAndLeavesTheModuleUnchanged) {
  ResNet nine(SmallConfig(9));
  const fs::path dir = temp_ / "model";
  SaveCheckpoint(dir, *nine, nullptr, ExampleManifest(nine->config(), 1));
  ResNet one(SmallConfig(1));
  const std::vector<torch::Tensor> before = Snapshot(*one);
  EXPECT_THAT(LearnMessageOf<std::runtime_error>([&] { LoadCheckpoint(dir, *one, nullptr); }),
              AllOf(HasSubstr("model.pt"), HasSubstr("parameter \"fc.weight\""),
                    HasSubstr("[9, 32] in the file but [1, 32] in the module")));
  EXPECT_TRUE(SameTensors(before, Snapshot(*one)));

  ResNetConfig wider = SmallConfig(9);
  wider.base_width = 8;
  ResNet wide(wider);
  EXPECT_THAT(LearnMessageOf<std::runtime_error>([&] { LoadCheckpoint(dir, *wide, nullptr); }),
              HasSubstr("parameter \"conv1.weight\" has shape [4, 3, 7, 7] in the file but "
                        "[8, 3, 7, 7]"));
}

TEST_F(CheckpointTest, AnotherNetworkIsRejected) {
  ResNet net(SmallConfig());
  const fs::path dir = temp_ / "model";
  SaveCheckpoint(dir, *net, nullptr, ExampleManifest(net->config(), 1));
  HourglassConfig config;
  config.stacks = 1;
  config.depth = 1;
  config.channels = 4;
  StackedHourglass hourglass(config);
  EXPECT_THAT(LearnMessageOf<std::runtime_error>([&] { LoadCheckpoint(dir, *hourglass, nullptr); }),
              HasSubstr("missing from the file"));
  ResNet no_head(SmallConfig(0));  // The file has "fc", the module does not.
  EXPECT_THAT(LearnMessageOf<std::runtime_error>([&] { LoadCheckpoint(dir, *no_head, nullptr); }),
              AllOf(HasSubstr("\"fc\""), HasSubstr("which the module lacks")));
}

TEST_F(CheckpointTest, GenericOverModuleTypes) {
  HourglassConfig config;
  config.stacks = 2;
  config.depth = 2;
  config.channels = 8;
  SeedTorch(5);
  StackedHourglass saved(config);
  const fs::path dir = temp_ / "hourglass";
  CheckpointManifest manifest;
  manifest.config = ToJson(config);
  SaveCheckpoint(dir, *saved, nullptr, manifest);
  SeedTorch(6);
  StackedHourglass loaded(config);
  LoadCheckpoint(dir, *loaded, nullptr);
  EXPECT_TRUE(SameTensors(Snapshot(*saved), Snapshot(*loaded)));
}

TEST_F(CheckpointTest, OptimizerStateOfAnotherShapeIsRejected) {
  ResNet net(SmallConfig());
  torch::optim::Adam optimizer(net->parameters());
  Train(net, optimizer, images_, 1);
  const fs::path dir = temp_ / "model";
  SaveCheckpoint(dir, *net, &optimizer, ExampleManifest(net->config(), 1));
  // The same network, but an optimizer over the head only.
  ResNet other(SmallConfig());
  torch::optim::Adam head_only(std::vector<torch::Tensor>{other->named_parameters()["fc.weight"]});
  EXPECT_THAT(LearnMessageOf<std::runtime_error>([&] { LoadCheckpoint(dir, *other, &head_only); }),
              HasSubstr("cannot restore the optimizer"));
}

TEST_F(CheckpointTest, RefusesToReplaceAFolderThatIsNotAModelFolder) {
  ResNet net(SmallConfig());
  const fs::path dir = temp_ / "results";
  io::WriteFileAtomically(dir / "notes.txt", "keep me");
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>(
                  [&] { SaveCheckpoint(dir, *net, nullptr, ExampleManifest(net->config(), 1)); }),
              AllOf(HasSubstr("refusing to replace"), HasSubstr("notes.txt")));
  EXPECT_EQ(io::ReadFileToString(dir / "notes.txt"), "keep me");
}

TEST_F(CheckpointTest, RefusesNonFiniteWeightsAndKeepsTheLastGoodCheckpoint) {
  ResNet net(SmallConfig());
  const fs::path dir = temp_ / "model";
  SaveCheckpoint(dir, *net, nullptr, ExampleManifest(net->config(), 1));
  {
    torch::NoGradGuard no_grad;
    net->named_parameters()["layer3.1.conv2.weight"][0][0][0][0] = NAN;
  }
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>(
                  [&] { SaveCheckpoint(dir, *net, nullptr, ExampleManifest(net->config(), 2)); }),
              AllOf(HasSubstr("\"layer3.1.conv2.weight\""), HasSubstr("NaN or infinite")));
  EXPECT_EQ(ReadCheckpointManifest(dir).step, 1);
  CheckpointManifest bad_metrics = ExampleManifest(net->config(), 2);
  bad_metrics.metrics["loss"] = NAN;
  ResNet good(SmallConfig());
  EXPECT_THROW(SaveCheckpoint(dir, *good, nullptr, bad_metrics), std::invalid_argument);
}

TEST(OptimizerHelpers, SetAndGetLearningRate) {
  ResNet net(SmallConfig());
  torch::optim::Adam adam(net->parameters(), torch::optim::AdamOptions(1e-3));
  SetLearningRate(adam, 2.5e-4);
  EXPECT_DOUBLE_EQ(GetLearningRate(adam), 2.5e-4);
  EXPECT_DOUBLE_EQ(static_cast<torch::optim::AdamOptions&>(adam.param_groups()[0].options()).lr(),
                   2.5e-4);
  torch::optim::SGD sgd(net->parameters(), torch::optim::SGDOptions(0.1));
  SetLearningRate(sgd, 0.01);
  EXPECT_DOUBLE_EQ(GetLearningRate(sgd), 0.01);
  EXPECT_THROW(SetLearningRate(sgd, -1.0), std::invalid_argument);
  EXPECT_THROW(SetLearningRate(sgd, NAN), std::invalid_argument);
}

}  // namespace
}  // namespace graspose::learn
