// The edge detectors (edge_networks.h), their inputs (edge_input.h) and the classifier
// (edge_classifier.h): the networks' shapes and parameter counts against the thesis, the losses
// against hand-computed values, distance normalisation, sampling, and bad input.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>

#include "graspose/cloth/detect/edge_classifier.h"
#include "graspose/cloth/detect/edge_input.h"
#include "graspose/cloth/detect/edge_networks.h"
#include "graspose/learn/checkpoint.h"
#include "graspose/learn/resnet.h"
#include "support/common/error_messages.h"
#include "support/common/temp_dir.h"

namespace graspose::cloth {
namespace {

using ::testing::HasSubstr;
using testing::MessageOf;

constexpr double kLn2 = 0.69314718055994530942;

TEST(LocalEdgeNet, HasTheThesisLayersAndParameterCount) {
  LocalEdgeNet net;
  // conv 1->32, 32->64, 64->128 (3x3, with bias), three batch norms, FC 2048->500->2.
  const int64_t expected = (1 * 32 * 9 + 32) + 2 * 32 + (32 * 64 * 9 + 64) + 2 * 64 +
                           (64 * 128 * 9 + 128) + 2 * 128 + (2048 * 500 + 500) + (500 * 2 + 2);
  EXPECT_EQ(expected, 1118622);
  EXPECT_EQ(learn::CountParameters(*net), expected);
  const torch::Tensor logits = net->forward(torch::zeros({5, 1, 50, 50}));
  EXPECT_EQ(logits.sizes(), (std::vector<int64_t>{5, 2}));
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] {
                net->forward(torch::zeros({5, 1, 48, 48}));
              }),
              HasSubstr("[N, 1, 50, 50] patches, got [5, 1, 48, 48]"));
}

TEST(GlobalEdgeNet, IsFullyConvolutionalWithNineSupervisedLayers) {
  GlobalEdgeNet net(GlobalEdgeNetConfig{});
  const GlobalEdgeOutputs outputs = net->forward(torch::zeros({2, 3, 64, 96}), true);
  EXPECT_EQ(outputs.out.sizes(), (std::vector<int64_t>{2, 3, 64, 96}));
  ASSERT_EQ(outputs.sides.size(), 9u);
  for (const torch::Tensor& side : outputs.sides) {
    EXPECT_EQ(side.sizes(), (std::vector<int64_t>{2, 3, 64, 96}));
  }
  EXPECT_TRUE(net->forward(torch::zeros({1, 3, 32, 32})).sides.empty());
  // Width 16 (the default): the size stated in edge_networks.h.
  EXPECT_EQ(learn::CountParameters(*net), 979822);
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] {
                net->forward(torch::zeros({1, 3, 40, 32}));
              }),
              HasSubstr("multiples of 16, got [1, 3, 40, 32]"));
}

TEST(EdgeLosses, LocalBinaryCrossEntropyMatchesEquation42) {
  // Logits (0, ln 3): P(physical) = 3/4.
  const torch::Tensor logits =
      torch::tensor({0.0, std::log(3.0), 0.0, std::log(3.0)}, torch::kFloat64).reshape({2, 2});
  const torch::Tensor targets = torch::tensor({1.0, 0.0}, torch::kFloat64);
  EXPECT_NEAR(LocalEdgeLoss(logits, targets).item<double>(),
              0.5 * (-std::log(0.75) - std::log(0.25)), 1e-12);
  EXPECT_NEAR(LocalPhysicalProbability(logits)[0].item<double>(), 0.75, 1e-12);
}

TEST(EdgeLosses, MultiLabelLossWeighsEachClassByItsRarity) {
  // One class, four pixels, one of them set: eps = 3/4. Logits 0: -log s = -log(1 - s) = ln 2.
  const torch::Tensor logits = torch::zeros({1, 1, 2, 2}, torch::kFloat64);
  const torch::Tensor targets =
      torch::tensor({1.0, 0.0, 0.0, 0.0}, torch::kFloat64).reshape({1, 1, 2, 2});
  EXPECT_NEAR(MultiLabelLoss(logits, targets).item<double>(), (0.75 * kLn2 + 3 * 0.25 * kLn2) / 4.0,
              1e-12);
  // A confident right answer costs almost nothing; classes add up.
  const torch::Tensor sure = (targets * 2 - 1) * 20;
  EXPECT_LT(MultiLabelLoss(sure, targets).item<double>(), 1e-8);
  const torch::Tensor two = torch::cat({logits, logits}, 1);
  EXPECT_NEAR(MultiLabelLoss(two, torch::cat({targets, targets}, 1)).item<double>(),
              2 * MultiLabelLoss(logits, targets).item<double>(), 1e-12);
}

TEST(EdgeLosses, TheEdgePixelWeightingWeighsTheOtherEdgeClassLikePositives) {
  // Four pixels: physical, fold, background, background. eps: 3/4, 3/4, 1/2. Logits 0.
  torch::Tensor targets = torch::zeros({1, 3, 1, 4}, torch::kFloat64);
  targets[0][kGlobalPhysical][0][0] = 1;
  targets[0][kGlobalFold][0][1] = 1;
  targets[0][kGlobalBackground][0][2] = 1;
  targets[0][kGlobalBackground][0][3] = 1;
  const torch::Tensor logits = torch::zeros_like(targets);
  // Thesis: edge pixels 0.75 + 0.25 + 0.5, background pixels 0.25 + 0.25 + 0.5 (times ln 2).
  EXPECT_NEAR(MultiLabelLoss(logits, targets).item<double>(), (1.5 + 1.5 + 1 + 1) / 4 * kLn2,
              1e-12);
  // Edge pixels: the fold pixel weighs 0.75 as a physical negative (and the physical pixel as a
  // fold negative).
  EXPECT_NEAR(MultiLabelLoss(logits, targets, MultiLabelWeighting::kEdgePixels).item<double>(),
              (2.0 + 2.0 + 1 + 1) / 4 * kLn2, 1e-12);
}

TEST(EdgeLosses, DeepSupervisionAddsLambdaTimesTheNineHeads) {
  torch::manual_seed(3);
  const torch::Tensor targets = (torch::rand({1, 3, 4, 4}) > 0.7).to(torch::kFloat32);
  GlobalEdgeOutputs outputs;
  outputs.out = torch::randn({1, 3, 4, 4});
  for (int i = 0; i < 9; ++i) outputs.sides.push_back(outputs.out * 0.5);
  const double out = MultiLabelLoss(outputs.out, targets).item<double>();
  const double side = MultiLabelLoss(outputs.sides[0], targets).item<double>();
  EXPECT_NEAR(DeeplySupervisedLoss(outputs, targets, 1.0).item<double>(), out + 9 * side, 1e-5);
  EXPECT_NEAR(DeeplySupervisedLoss(outputs, targets, 0.0).item<double>(), out, 1e-6);
  outputs.sides.pop_back();
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { DeeplySupervisedLoss(outputs, targets, 1); }),
              HasSubstr("8 supervision heads, 9 expected"));
}

TEST(EdgeLosses, GlobalProbabilityIsPhysicalAgainstFold) {
  torch::Tensor logits = torch::zeros({1, 3, 1, 2});
  logits[0][kGlobalPhysical][0][1] = 3.0;
  logits[0][kGlobalFold][0][1] = -3.0;
  const torch::Tensor p = GlobalPhysicalProbability(logits);
  EXPECT_NEAR(p[0][0][0].item<double>(), 0.5, 1e-5);
  const double s = 1.0 / (1.0 + std::exp(-3.0));
  EXPECT_NEAR(p[0][0][1].item<double>(), s / (s + (1.0 - s)), 1e-5);
}

// A flat 0.40 x 0.60 m cloth at z before a wall at 3 m, seen with f = 365 px, with a 3 cm
// step (a fold) down its middle.
cv::Mat SyntheticDepth(double z, double f = 365.0) {
  cv::Mat depth(424, 512, CV_32FC1, cv::Scalar(3.0f));
  const int w = static_cast<int>(std::lround(0.40 * f / z));
  const int h = static_cast<int>(std::lround(0.60 * f / z));
  const cv::Rect cloth(256 - w / 2, 212 - h / 2, w, h);
  depth(cloth).setTo(z);
  depth(cv::Rect(cloth.x + w / 2, cloth.y, w - w / 2, h)).setTo(z + 0.03);
  return depth;
}

EdgeFrame Prepare(double z, const EdgeInputConfig& config = {}) {
  const cv::Mat depth = SyntheticDepth(z);
  DepthEdgeConfig edges_config;
  return PrepareEdgeFrame(depth, ExtractDepthEdges(depth, z, edges_config), 365.0, z,
                          edges_config.band_half_width_m, config);
}

TEST(EdgeInput, ResamplesEveryDistanceToTheSameMetricScale) {
  const EdgeFrame near = Prepare(1.0);
  const EdgeFrame far = Prepare(1.8);
  EXPECT_NEAR(near.local_scale, 1.0, 1e-12);
  EXPECT_NEAR(far.local_scale, 1.8, 1e-12);
  // 0.40 m = 146 px at 365 px/m, plus a patch's padding either side.
  EXPECT_NEAR(near.local_depth.cols, 146 + 50, 2);
  EXPECT_NEAR(far.local_depth.cols, near.local_depth.cols, 3);
  EXPECT_NEAR(far.local_depth.rows, near.local_depth.rows, 3);
  // The window's band: 0.40 x 0.60 m at 182.5 px/m at both distances.
  const double band_near = near.global_input[1].sum().item<double>();
  const double band_far = far.global_input[1].sum().item<double>();
  EXPECT_NEAR(band_near, 0.40 * 0.60 * 182.5 * 182.5, 0.03 * band_near);
  EXPECT_NEAR(band_far, band_near, 0.05 * band_near);
  // Depth is relative to the gripper: the step reads 0.03 / 0.25 on both.
  EXPECT_NEAR(near.global_input[0].max().item<double>(), 0.12, 1e-3);
  EXPECT_NEAR(far.global_input[0].max().item<double>(), 0.12, 1e-3);
}

TEST(EdgeInput, TheWindowFollowsTheClothNotOtherThingsInTheBand) {
  // The free gripper: a 12 px blob at the cloth's depth far to the side.
  cv::Mat depth = SyntheticDepth(1.0);
  const EdgeFrame alone = Prepare(1.0);
  depth(cv::Rect(480, 40, 12, 12)).setTo(1.0);
  DepthEdgeConfig edges_config;
  edges_config.min_component_px = 20;
  const EdgeFrame with_blob = PrepareEdgeFrame(depth, ExtractDepthEdges(depth, 1.0, edges_config),
                                               365.0, 1.0, 0.25, EdgeInputConfig{});
  EXPECT_EQ(with_blob.global_origin, alone.global_origin);
  EXPECT_EQ(LargestPart(with_blob.edges.band), LargestPart(alone.edges.band));
}

TEST(EdgeInput, PatchesAreRelativeDepthWithTheBackgroundFar) {
  const EdgeInputConfig config;
  const EdgeFrame frame = Prepare(1.0);
  // The edge pixel nearest the middle of the fold's step, and one on the left silhouette.
  int step = -1, side = -1;
  for (size_t i = 0; i < frame.edges.pixels.size(); ++i) {
    const cv::Point p = frame.edges.pixels[i];
    if (p.y == 212 && std::abs(p.x - 256) <= 1 && step < 0) step = static_cast<int>(i);
    if (p.y == 212 && p.x < 190 && side < 0) side = static_cast<int>(i);
  }
  ASSERT_GE(step, 0);
  ASSERT_GE(side, 0);
  const torch::Tensor patches = ExtractPatches(frame, {step, side}, config);
  ASSERT_EQ(patches.sizes(), (std::vector<int64_t>{2, 1, 50, 50}));
  const auto a = patches.accessor<float, 4>();
  // Across the step: one side 0, the other +0.3 (3 cm / 10 cm), or -0.3 (from the far side).
  EXPECT_NEAR(std::abs(a[0][0][25][5] - a[0][0][25][45]), 0.3, 1e-5);
  // Beyond the silhouette the background reads +1 (far); the cloth side is near 0.
  EXPECT_FLOAT_EQ(a[1][0][25][2], 1.0f);
  EXPECT_NEAR(a[1][0][25][47], 0.0, 1e-5);
  const torch::Tensor mirrored = ExtractPatches(frame, {side}, config, true);
  EXPECT_TRUE(torch::equal(mirrored[0], patches[1].flip({2})));
}

TEST(EdgeInput, WindowsLabelsWithTheDepthsGeometry) {
  const EdgeInputConfig config;
  const EdgeFrame frame = Prepare(1.4);
  const cv::Mat window = GlobalWindow(frame, frame.edges.edges, config);
  // The window's edge channel is the edges' window.
  const torch::Tensor channel = frame.global_input[2];
  int differ = 0;
  for (int r = 0; r < window.rows; ++r) {
    for (int c = 0; c < window.cols; ++c) {
      differ += (window.at<uint8_t>(r, c) != 0) != (channel[r][c].item<float>() > 0.5f);
    }
  }
  EXPECT_EQ(differ, 0);
  EXPECT_GT(cv::countNonZero(window), 100);
}

TEST(SampleEdgePixels, KeepsEveryPixelWhenThereAreFewAndOnePerCellOtherwise) {
  std::vector<cv::Point> pixels;
  for (int x = 0; x < 300; ++x) pixels.emplace_back(x, 10 + x / 3);
  const LocalSampling all = SampleEdgePixels(pixels, 300);
  EXPECT_EQ(all.samples.size(), 300u);
  const LocalSampling some = SampleEdgePixels(pixels, 50);
  EXPECT_LE(some.samples.size(), 50u);
  EXPECT_GE(some.samples.size(), 25u);
  ASSERT_EQ(some.source.size(), pixels.size());
  for (size_t i = 0; i < pixels.size(); ++i) {
    const cv::Point q =
        pixels[static_cast<size_t>(some.samples[static_cast<size_t>(some.source[i])])];
    EXPECT_LE(std::abs(q.x - pixels[i].x), 12) << i;
  }
}

camera::Intrinsics Kinect() {
  camera::Intrinsics k;
  k.width_px = 512;
  k.height_px = 424;
  k.fx = k.fy = 365.0;
  k.cx = 255.5;
  k.cy = 211.5;
  return k;
}

TEST(EdgeClassifier, ClassifiesEveryEdgePixelAndLoadsWhatItSaved) {
  torch::manual_seed(1);
  EdgeModelConfig config;
  EdgeClassifier model(config, LocalEdgeNet(), GlobalEdgeNet(config.global_net));
  EdgeClassifyOptions options;
  options.max_local_patches = 100;
  const cv::Mat depth = SyntheticDepth(1.0);
  const ClassifiedEdges out = model.Classify(depth, Kinect(), 1.0, options);
  const size_t n = out.frame.edges.pixels.size();
  ASSERT_GT(n, 100u);
  EXPECT_LE(out.local_patches, 100);
  EXPECT_GE(out.local_patches, 50);
  ASSERT_EQ(out.fused.size(), n);
  for (size_t i = 0; i < n; ++i) {
    EXPECT_NEAR(out.fused[i], 0.6 * out.local[i] + 0.4 * out.global[i], 1e-6);
    EXPECT_EQ(out.physical[i], out.fused[i] >= 0.5f ? 1 : 0);
  }
  EXPECT_EQ(DrawEdgeOverlay(out, depth).size(), depth.size());

  const graspose::testing::TempDir dir;
  WriteEdgeModelFile(dir.path(), config);
  learn::CheckpointManifest manifest;
  manifest.model = kLocalEdgeModelName;
  learn::SaveCheckpoint(dir / "local", *model.local(), nullptr, manifest);
  manifest.model = kGlobalEdgeModelName;
  learn::SaveCheckpoint(dir / "global", *model.global(), nullptr, manifest);
  const ClassifiedEdges again =
      EdgeClassifier::Load(dir.path()).Classify(depth, Kinect(), 1.0, options);
  EXPECT_EQ(again.fused, out.fused);
}

TEST(EdgeClassifier, RefusesAnotherNetworksFolderAndBadDepth) {
  const graspose::testing::TempDir dir;
  EdgeModelConfig config;
  WriteEdgeModelFile(dir.path(), config);
  learn::CheckpointManifest manifest;
  manifest.model = kLocalEdgeModelName;
  learn::SaveCheckpoint(dir / "local", *LocalEdgeNet(), nullptr, manifest);
  manifest.model = "ape_rotation";
  learn::SaveCheckpoint(dir / "global", *learn::ResNet(learn::ResNetConfig{}), nullptr, manifest);
  EXPECT_THAT(MessageOf<std::runtime_error>([&] { EdgeClassifier::Load(dir.path()); }),
              HasSubstr("holds \"ape_rotation\", not the cloth global edge detector"));
  EXPECT_THAT(MessageOf<std::runtime_error>([&] { EdgeClassifier::Load(dir / "nothing"); }),
              HasSubstr("edge_model.json is missing"));

  EdgeClassifier model(config, LocalEdgeNet(), GlobalEdgeNet(config.global_net));
  const EdgeClassifyOptions options;
  const cv::Mat depth = SyntheticDepth(1.0);
  EXPECT_THAT(MessageOf<std::invalid_argument>(
                  [&] { model.Classify(depth(cv::Rect(0, 0, 500, 400)), Kinect(), 1.0, options); }),
              HasSubstr("intrinsics are for 512x424 but the depth image is 500x400"));
  EXPECT_THAT(MessageOf<std::invalid_argument>(
                  [&] { model.Classify(cv::Mat(424, 512, CV_8UC3), Kinect(), 1.0, options); }),
              HasSubstr("8-bit colour"));
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] {
                model.Classify(cv::Mat::zeros(424, 512, CV_16UC1), Kinect(), 1.0, options);
              }),
              HasSubstr("every pixel is 0"));
  EXPECT_THAT(
      MessageOf<std::invalid_argument>([&] { model.Classify(depth, Kinect(), 2.0, options); }),
      HasSubstr("no cloth"));
}

TEST(EstimateClothDepth, FindsTheNearestLargeSurface) {
  // The cloth's two halves are at 1.20 and 1.23 m; the wall at 3 m is larger but farther.
  EXPECT_NEAR(EstimateClothDepth(SyntheticDepth(1.2)), 1.215, 0.016);
  cv::Mat empty(100, 100, CV_32FC1, cv::Scalar(0.0f));
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { EstimateClothDepth(empty); }),
              HasSubstr("no reading"));
}

}  // namespace
}  // namespace graspose::cloth
