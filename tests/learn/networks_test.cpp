// ResNet, stacked hourglass and torch set-up (one executable: each torch test file costs
// ~10 s to compile on two cores).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <ATen/Parallel.h>

#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "graspose/learn/hourglass.h"
#include "graspose/learn/resnet.h"
#include "graspose/learn/torch_setup.h"
#include "support/common/learn_test_util.h"

namespace graspose::learn {
namespace {

using graspose::testing::LearnMessageOf;
using ::testing::AllOf;
using ::testing::HasSubstr;

ResNetConfig TinyResNet(int depth, int input_channels, int num_outputs) {
  ResNetConfig config;
  config.depth = depth;
  config.input_channels = input_channels;
  config.base_width = 4;  // Tiny: shapes do not depend on the width beyond FeatureSize.
  config.num_outputs = num_outputs;
  return config;
}

std::set<std::string> ParameterNames(const torch::nn::Module& module) {
  std::set<std::string> names;
  for (const auto& item : module.named_parameters()) names.insert(item.key());
  for (const auto& item : module.named_buffers()) names.insert(item.key());
  return names;
}

// ----- ResNet -----

TEST(ResNet, ParameterCountsMatchTorchvision) {
  // torchvision.models.resnetN(num_classes=1000): sum(p.numel() for p in m.parameters()).
  const std::vector<std::pair<int, int64_t>> expected = {
      {18, 11689512}, {34, 21797672}, {50, 25557032}, {101, 44549160}, {152, 60192808}};
  for (const auto& [depth, count] : expected) {
    ResNetConfig config;
    config.depth = depth;
    config.num_outputs = 1000;
    const ResNet net(config);
    EXPECT_EQ(CountParameters(*net), count) << "ResNet-" << depth;
    EXPECT_EQ(CountParameters(*net, /*trainable_only=*/true), count) << "ResNet-" << depth;
  }
}

TEST(ResNet, FourInputChannelsAddOnlyStemWeights) {
  ResNetConfig config;
  config.depth = 152;
  config.num_outputs = 1;
  const int64_t rgb = CountParameters(*ResNet(config));
  config.input_channels = 4;
  // One more input channel of the 7x7 conv with 64 filters: 64 * 7 * 7 weights.
  EXPECT_EQ(CountParameters(*ResNet(config)) - rgb, 64 * 7 * 7);
}

TEST(ResNet, ParameterNamesFollowTorchvision) {
  ResNetConfig config = TinyResNet(50, 3, 10);
  const std::set<std::string> names = ParameterNames(*ResNet(config));
  for (const char* name :
       {"conv1.weight", "bn1.weight", "bn1.running_mean", "layer1.0.conv1.weight",
        "layer1.0.conv3.weight", "layer1.0.downsample.0.weight",
        "layer1.0.downsample.1.running_var", "layer4.2.bn3.bias", "fc.weight", "fc.bias"}) {
    EXPECT_EQ(names.count(name), 1u) << name;
  }
  EXPECT_EQ(names.count("layer1.1.downsample.0.weight"), 0u);
  config.num_outputs = 0;
  EXPECT_EQ(ParameterNames(*ResNet(config)).count("fc.weight"), 0u);
}

TEST(ResNet, ForwardShapesForAllDepthsAndChannels) {
  for (const int depth : {18, 34, 50, 101, 152}) {
    for (const int channels : {3, 4}) {
      ResNet head(TinyResNet(depth, channels, 9));
      const torch::Tensor images = torch::randn({2, channels, 32, 32});
      const torch::Tensor outputs = head->forward(images);
      EXPECT_EQ(outputs.sizes(), (std::vector<int64_t>{2, 9})) << depth << " " << channels;
      EXPECT_TRUE(torch::isfinite(outputs).all().item<bool>());

      ResNet backbone(TinyResNet(depth, channels, 0));
      const torch::Tensor features = backbone->forward(images);
      EXPECT_EQ(features.sizes(), (std::vector<int64_t>{2, backbone->FeatureSize()}));
      EXPECT_EQ(backbone->FeatureSize(), depth >= 50 ? 4 * 8 * 4 : 8 * 4);
    }
  }
}

TEST(ResNet, AcceptsAnyImageSizeInEvalMode) {
  ResNet net(TinyResNet(18, 3, 1));
  net->eval();
  torch::NoGradGuard no_grad;
  for (const auto& [height, width] : std::vector<std::pair<int, int>>{{1, 1}, {37, 45}, {64, 20}}) {
    EXPECT_EQ(net->forward(torch::randn({1, 3, height, width})).sizes(),
              (std::vector<int64_t>{1, 1}));
  }
}

TEST(ResNet, RejectsBadInputNamingTheShape) {
  ResNet net(TinyResNet(18, 4, 1));
  EXPECT_THAT(
      LearnMessageOf<std::invalid_argument>([&] {
        net->forward(torch::randn({2, 3, 32, 32}));
      }),
      AllOf(HasSubstr("ResNet input"), HasSubstr("[B, 4, H, W]"), HasSubstr("[2, 3, 32, 32]")));
  EXPECT_THROW(net->forward(torch::randn({4, 32, 32})), std::invalid_argument);
  EXPECT_THROW(net->forward(torch::zeros({1, 4, 8, 8}, torch::kInt64)), std::invalid_argument);
  EXPECT_THROW(ResNet(TinyResNet(20, 3, 1)), std::invalid_argument);
}

TEST(ResNet, BlocksStrideAndExpandAsDocumented) {
  const torch::Tensor x = torch::randn({2, 4, 7, 9});
  EXPECT_EQ(BasicBlock(4, 8, 2, false)->forward(x).sizes(), (std::vector<int64_t>{2, 8, 4, 5}));
  EXPECT_EQ(Bottleneck(4, 2, 2, false)->forward(x).sizes(), (std::vector<int64_t>{2, 8, 4, 5}));
  EXPECT_EQ(Bottleneck(4, 3, 1, false)->forward(x).sizes(), (std::vector<int64_t>{2, 12, 7, 9}));
  EXPECT_THROW(BasicBlock(4, 8, 3, false), std::invalid_argument);
}

TEST(ResNet, ZeroInitResidualMakesBlocksStartAsIdentity) {
  // With the last batch norm at zero, an identity-shortcut block computes relu(0 + x).
  const torch::Tensor x = torch::randn({2, 8, 5, 5});
  BasicBlock basic(8, 8, 1, /*zero_init_residual=*/true);
  Bottleneck bottleneck(8, 2, 1, /*zero_init_residual=*/true);
  EXPECT_TRUE(torch::equal(basic->forward(x), torch::relu(x)));
  EXPECT_TRUE(torch::equal(bottleneck->forward(x), torch::relu(x)));
  BasicBlock plain(8, 8, 1, /*zero_init_residual=*/false);
  EXPECT_FALSE(torch::equal(plain->forward(x), torch::relu(x)));
}

TEST(ResNet, InitialisationIsDeterministicGivenTheSeed) {
  const auto first_weights = [](uint64_t seed) {
    SeedTorch(seed);
    return ResNet(TinyResNet(18, 3, 9))->named_parameters()["layer2.0.conv1.weight"].clone();
  };
  EXPECT_TRUE(torch::equal(first_weights(5), first_weights(5)));
  EXPECT_FALSE(torch::equal(first_weights(5), first_weights(6)));
}

TEST(ResNet, WorksInDoublePrecision) {
  ResNet net(TinyResNet(18, 3, 2));
  net->to(torch::kFloat64);
  EXPECT_EQ(net->forward(torch::randn({2, 3, 16, 16}, torch::kFloat64)).scalar_type(),
            torch::kFloat64);
}

// ----- stacked hourglass -----

HourglassConfig TinyHourglass(int stacks, int depth, int heatmaps) {
  HourglassConfig config;
  config.stacks = stacks;
  config.depth = depth;
  config.channels = 16;
  config.num_heatmaps = heatmaps;
  return config;
}

TEST(StackedHourglass, OneHeatmapPerStackAtQuarterResolution) {
  for (const int stacks : {1, 2, 3}) {
    StackedHourglass net(TinyHourglass(stacks, 2, 3));
    const std::vector<torch::Tensor> heatmaps = net->forward(torch::randn({2, 3, 64, 48}));
    ASSERT_EQ(heatmaps.size(), static_cast<size_t>(stacks));
    for (const torch::Tensor& heatmap : heatmaps) {
      EXPECT_EQ(heatmap.sizes(), (std::vector<int64_t>{2, 3, 16, 12}));
      EXPECT_TRUE(torch::isfinite(heatmap).all().item<bool>());
    }
  }
}

TEST(StackedHourglass, OddInputSizesFollowHeatmapSize) {
  EXPECT_EQ(StackedHourglassImpl::HeatmapSize(64), 16);
  EXPECT_EQ(StackedHourglassImpl::HeatmapSize(63), 16);
  EXPECT_EQ(StackedHourglassImpl::HeatmapSize(62), 15);
  StackedHourglass net(TinyHourglass(2, 3, 1));
  net->eval();
  torch::NoGradGuard no_grad;
  // 63 -> 16 and 50 -> 12: both odd levels inside the hourglass (12 -> 6 -> 3 -> 1).
  const std::vector<torch::Tensor> heatmaps = net->forward(torch::randn({1, 3, 63, 50}));
  EXPECT_EQ(heatmaps.back().sizes(), (std::vector<int64_t>{1, 1, 16, 12}));
}

TEST(StackedHourglass, RejectsInputsTooSmallForTheDepth) {
  StackedHourglass net(TinyHourglass(1, 4, 1));
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>([&] {
                net->forward(torch::randn({1, 3, 32, 64}));
              }),
              AllOf(HasSubstr("[1, 3, 32, 64]"), HasSubstr("depth 4"), HasSubstr("8 x 16"),
                    HasSubstr(">= 16 x 16")));
  EXPECT_NO_THROW(net->forward(torch::randn({2, 3, 64, 64})));
  EXPECT_THROW(net->forward(torch::randn({2, 4, 64, 64})), std::invalid_argument);
}

TEST(StackedHourglass, ThesisConfigurationRuns) {
  // 2 stacks of depth-4 hourglasses with 256 channels, RGB in, one centre heatmap out.
  StackedHourglass net{HourglassConfig{}};
  net->eval();
  torch::NoGradGuard no_grad;
  const std::vector<torch::Tensor> heatmaps = net->forward(torch::randn({1, 3, 64, 64}));
  ASSERT_EQ(heatmaps.size(), 2u);
  EXPECT_EQ(heatmaps[1].sizes(), (std::vector<int64_t>{1, 1, 16, 16}));
}

TEST(StackedHourglass, IntermediateSupervisionReachesOnlyEarlierStacks) {
  StackedHourglass net(TinyHourglass(2, 2, 1));
  const std::vector<torch::Tensor> heatmaps = net->forward(torch::randn({2, 3, 32, 32}));
  heatmaps[0].pow(2).mean().backward();
  const auto parameters = net->named_parameters();
  const auto has_gradient = [&](const std::string& name) {
    const torch::Tensor grad = parameters[name].grad();
    return grad.defined() && grad.abs().sum().item<double>() > 0;
  };
  EXPECT_TRUE(has_gradient("stem_conv.weight"));
  EXPECT_TRUE(has_gradient("heads.0.weight"));
  // The second stack lies after the first stack's output.
  EXPECT_FALSE(has_gradient("heads.1.weight"));
  EXPECT_FALSE(has_gradient("feature_merges.0.weight"));
  net->zero_grad();
  net->forward(torch::randn({2, 3, 32, 32})).back().pow(2).mean().backward();
  EXPECT_TRUE(has_gradient("heads.1.weight"));
  EXPECT_TRUE(has_gradient("heatmap_merges.0.weight"));
}

// ----- torch set-up -----

TEST(TorchSetup, SetsThreadsFromConfigOrProcess) {
  TorchConfig config;
  config.device = "cpu";
  config.threads = 2;
  TorchRuntime runtime = SetUpTorch(config);
  EXPECT_EQ(runtime.threads, 2);
  EXPECT_EQ(at::get_num_threads(), 2);
  EXPECT_EQ(runtime.device.type(), c10::DeviceType::CPU);

  config.threads = 0;
  core::ProcessInfo process;
  process.threads = 1;
  runtime = SetUpTorch(config, process);
  EXPECT_EQ(runtime.threads, 1);
  EXPECT_EQ(at::get_num_threads(), 1);
  EXPECT_THAT(runtime.Describe(), HasSubstr("cpu, 1 thread"));
}

TEST(TorchSetup, InteropThreadsCanBeRequestedRepeatedly) {
  TorchConfig config;
  config.device = "cpu";
  config.interop_threads = 1;
  EXPECT_EQ(SetUpTorch(config).interop_threads, 1);
  // libtorch takes the inter-op count once per process: a different later value is ignored.
  config.interop_threads = 3;
  EXPECT_EQ(SetUpTorch(config).interop_threads, 1);
}

TEST(TorchSetup, SeedsTorchGenerators) {
  TorchConfig config;
  config.device = "cpu";
  config.seed = 42;
  SetUpTorch(config);
  const torch::Tensor first = torch::rand({4});
  SeedTorch(42);
  EXPECT_TRUE(torch::equal(torch::rand({4}), first));
  EXPECT_EQ(SetUpTorch(config).seed, 42u);
}

TEST(TorchSetup, DeviceResolution) {
  EXPECT_EQ(ResolveDevice("cpu").type(), c10::DeviceType::CPU);
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>([] { ResolveDevice("gpu"); }),
              AllOf(HasSubstr("\"gpu\""), HasSubstr("\"cuda:N\"")));
  TorchConfig config;
  config.device = "cpu";
  const bool cuda = SetUpTorch(config).cuda_available;
  if (cuda) {
    EXPECT_EQ(ResolveDevice("cuda").type(), c10::DeviceType::CUDA);
    EXPECT_EQ(ResolveDevice("auto").type(), c10::DeviceType::CUDA);
    EXPECT_THROW(ResolveDevice("cuda:999"), std::runtime_error);
  } else {
    EXPECT_EQ(ResolveDevice("auto").type(), c10::DeviceType::CPU);
    EXPECT_THAT(LearnMessageOf<std::runtime_error>([] { ResolveDevice("cuda"); }),
                AllOf(HasSubstr("\"cuda\" requested"), HasSubstr("no CUDA device")));
    EXPECT_THROW(ResolveDevice("cuda:1"), std::runtime_error);
  }
}

TEST(TorchSetup, ConfigValidationAndJson) {
  TorchConfig config;
  config.threads = 3;
  config.interop_threads = 1;
  config.device = "cuda:1";
  config.seed = 123456789012345ULL;
  config.deterministic = true;
  const TorchConfig back = TorchConfigFromJson(ToJson(config), "test");
  EXPECT_EQ(ToJson(back), ToJson(config));
  EXPECT_EQ(back.seed, config.seed);
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>([] {
                TorchConfigFromJson({{"device", "tpu"}}, "torch.json");
              }),
              AllOf(HasSubstr("torch.json"), HasSubstr("\"tpu\"")));
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>([] {
                TorchConfigFromJson({{"threads", -1}}, "torch.json");
              }),
              HasSubstr("threads (-1)"));
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>([] {
                TorchConfigFromJson({{"seed", -5}}, "torch.json");
              }),
              HasSubstr("seed"));
  EXPECT_THROW(TorchConfigFromJson({{"thread", 1}}, "torch.json"), std::invalid_argument);
}

}  // namespace
}  // namespace graspose::learn
