// The APE networks in libtorch (ape_network.h): shapes, the SVD rotation layer, image tensors,
// batches, the loss terms recomputed independently, overfitting a tiny batch, and a
// checkpoint round trip. Tiny configs keep the whole file to seconds on one CPU thread.
#include "graspose/rigid/ape/ape_network.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <ATen/Parallel.h>
#include <torch/optim/adam.h>

#include <Eigen/Core>
#include <cmath>
#include <opencv2/core.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "graspose/core/random.h"
#include "graspose/geometry/rotation.h"
#include "graspose/learn/checkpoint.h"
#include "graspose/learn/torch_setup.h"
#include "support/common/error_messages.h"
#include "support/common/temp_dir.h"

namespace graspose::rigid {
namespace {

using graspose::testing::MessageOf;
using graspose::testing::TempDir;
using ::testing::AllOf;
using ::testing::HasSubstr;

// float32 arithmetic on values of order 1 to 1000 (the heatmap losses are scaled by 1000).
constexpr double kFloatTolerance = 1e-5;
// Orthonormality of the SVD layer's float32 output.
constexpr double kRotationFloatTolerance = 1e-5;

// After overfitting 4 random rotations (150 Adam steps, lr 1e-3), the tiny rotation network's
// mean geodesic error: 0.010-0.025 rad measured over six data/weight seeds (0.021 for the
// seeds below), from ~2 rad at the start. 0.15 rad (8.6 deg) leaves a 6x margin and still
// fails a network that merely predicts one compromise rotation for all four (~1 rad or more).
constexpr double kRotationBound_rad = 0.15;

const c10::Device kCpu(c10::DeviceType::CPU);

// Crops of 32 px, a 64 x 48 detector, hourglasses of depth 2 with 8 channels and ResNet-18s of
// base width 4: every code path of the cpu preset at a fraction of its cost.
ApeNetworkConfig TinyConfig() {
  ApeNetworkConfig config = ApeNetworkPreset("cpu");
  config.crop_size_px = 32;
  config.position.stacks = 2;
  config.position.depth = 2;
  config.position.channels = 8;
  config.detector_width_px = 64;
  config.detector_height_px = 48;
  config.detector.stacks = 1;
  config.detector.depth = 2;
  config.detector.channels = 8;
  config.depth.base_width = 4;
  config.rotation.base_width = 4;
  config.ValidateOrThrow();
  return config;
}

class ApeNetworkTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // One thread: the tests stay deterministic and leave the other core alone.
    at::set_num_threads(1);
    learn::SeedTorch(1);
  }
};

cv::Mat RandomImage(int rows, int cols, core::Rng& rng) {
  cv::Mat image(rows, cols, CV_8UC3);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      cv::Vec3b& pixel = image.at<cv::Vec3b>(r, c);
      for (int k = 0; k < 3; ++k) pixel[k] = static_cast<uint8_t>(rng.UniformInt(0, 255));
    }
  }
  return image;
}

Eigen::Matrix3d RandomRotation(core::Rng& rng) {
  return geometry::ExpSO3(
      Eigen::Vector3d(rng.Uniform(-2, 2), rng.Uniform(-2, 2), rng.Uniform(-2, 2)));
}

// Samples with random images and targets of the right ranges (the sampler's geometry is tested
// in ape_data_test.cpp).
std::vector<ApeSample> SyntheticSamples(const ApeNetworkConfig& config, int count, uint64_t seed) {
  core::Rng rng(seed);
  std::vector<ApeSample> samples;
  const int size = config.crop_size_px;
  for (int i = 0; i < count; ++i) {
    ApeSample sample;
    sample.detector_image = RandomImage(config.detector_height_px, config.detector_width_px, rng);
    sample.detector_centre_px = Eigen::Vector2d(rng.Uniform(8, config.detector_width_px - 8),
                                                rng.Uniform(8, config.detector_height_px - 8));
    sample.detector_size_px = Eigen::Vector2d(rng.Uniform(8, 30), rng.Uniform(8, 30));
    sample.crop = RandomImage(size, size, rng);
    sample.rotation_crop = sample.crop.clone();
    sample.rotation_crop.row(0).setTo(cv::Scalar::all(0));
    sample.window = CropWindow{Eigen::Vector2d(100, 80), 40.0};
    sample.origin_in_crop_px = Eigen::Vector2d(rng.Uniform(6, size - 6), rng.Uniform(6, size - 6));
    sample.normalised_depth = rng.Uniform(1.0, 3.0);
    const double x = rng.Uniform(0, size / 2), y = rng.Uniform(0, size / 2);
    sample.box_in_crop =
        geometry::Box2{x, y, x + rng.Uniform(4, size / 2), y + rng.Uniform(4, size / 2)};
    sample.rotation_target = RandomRotation(rng);
    samples.push_back(sample);
  }
  return samples;
}

double Scalar(const torch::Tensor& t) { return t.item<double>(); }

// ---------------------------------------------------------------------------------------------
// Networks

TEST_F(ApeNetworkTest, ForwardShapesOfTheFourNetworks) {
  const ApeNetworkConfig config = TinyConfig();
  ApeNetwork network(config);
  network->eval();
  torch::NoGradGuard no_grad;
  const int64_t batch = 3;
  const std::vector<torch::Tensor> detector =
      network->ForwardDetector(torch::randn({batch, 3, 48, 64}));
  ASSERT_EQ(detector.size(), 1u);
  EXPECT_EQ(detector[0].sizes(), (std::vector<int64_t>{batch, 3, 12, 16}));
  const torch::Tensor crops = torch::randn({batch, 3, 32, 32});
  const std::vector<torch::Tensor> position = network->ForwardPosition(crops);
  ASSERT_EQ(position.size(), 2u);  // One per stack.
  for (const torch::Tensor& heatmap : position) {
    EXPECT_EQ(heatmap.sizes(), (std::vector<int64_t>{batch, 1, 8, 8}));
  }
  const torch::Tensor depth = network->ForwardDepth(crops, position.back());
  EXPECT_EQ(depth.sizes(), (std::vector<int64_t>{batch, 5}));  // Depth, then the box.
  const torch::Tensor rotation = network->ForwardRotation(crops);
  EXPECT_EQ(rotation.sizes(), (std::vector<int64_t>{batch, 3, 3}));
  for (const torch::Tensor& t : {detector[0], position[1], depth, rotation}) {
    EXPECT_EQ(t.scalar_type(), torch::kFloat32);
    EXPECT_TRUE(torch::isfinite(t).all().item<bool>());
  }
  // The four sub-networks are registered under their documented names.
  std::vector<std::string> names;
  for (const auto& child : network->named_children()) names.push_back(child.key());
  EXPECT_THAT(names, ::testing::UnorderedElementsAre("detector", "position", "depth", "rotation"));
  EXPECT_THROW(ApeNetwork([] {
                 ApeNetworkConfig bad = TinyConfig();
                 bad.rotation.num_outputs = 6;
                 return bad;
               }()),
               std::invalid_argument);
}

TEST_F(ApeNetworkTest, ForwardRotationReturnsRotations) {
  ApeNetwork network(TinyConfig());
  network->eval();
  torch::NoGradGuard no_grad;
  // Inputs of several scales, so the 9 raw outputs are far from orthonormal.
  const torch::Tensor crops =
      torch::cat({torch::randn({4, 3, 32, 32}), 10.0 * torch::randn({4, 3, 32, 32}),
                  torch::zeros({1, 3, 32, 32})});
  const torch::Tensor R = network->ForwardRotation(crops).to(torch::kFloat64);
  ASSERT_EQ(R.size(0), 9);
  const torch::Tensor RtR = torch::matmul(R.transpose(1, 2), R);
  EXPECT_LT(Scalar((RtR - torch::eye(3, torch::kFloat64)).abs().max()), kRotationFloatTolerance);
  EXPECT_LT(Scalar((at::linalg_det(R) - 1.0).abs().max()), kRotationFloatTolerance);
}

// ---------------------------------------------------------------------------------------------
// Tensors and batches

TEST(CollateApeSamples, BuildsTheDocumentedShapesAndHeatmapCoordinates) {
  const ApeNetworkConfig config = TinyConfig();
  const std::vector<ApeSample> samples = SyntheticSamples(config, 3, 4);
  const ApeBatch batch = CollateApeSamples(samples, config);
  EXPECT_EQ(batch.size(), 3);
  EXPECT_EQ(batch.detector_images.sizes(), (std::vector<int64_t>{3, 3, 48, 64}));
  EXPECT_EQ(batch.detector_centres.sizes(), (std::vector<int64_t>{3, 2}));
  EXPECT_EQ(batch.detector_sizes.sizes(), (std::vector<int64_t>{3, 2}));
  EXPECT_EQ(batch.crops.sizes(), (std::vector<int64_t>{3, 3, 32, 32}));
  EXPECT_EQ(batch.rotation_crops.sizes(), (std::vector<int64_t>{3, 3, 32, 32}));
  EXPECT_EQ(batch.origin_centres.sizes(), (std::vector<int64_t>{3, 2}));
  EXPECT_EQ(batch.depths.sizes(), (std::vector<int64_t>{3}));
  EXPECT_EQ(batch.boxes.sizes(), (std::vector<int64_t>{3, 4}));
  for (int64_t i = 0; i < 3; ++i) {
    const Eigen::Vector4d code =
        EncodeCropBox(samples[static_cast<size_t>(i)].box_in_crop, config.crop_size_px);
    for (int k = 0; k < 4; ++k) EXPECT_NEAR(Scalar(batch.boxes[i][k]), code[k], 1e-6);
  }
  EXPECT_EQ(batch.rotations.sizes(), (std::vector<int64_t>{3, 3, 3}));
  for (int64_t i = 0; i < 3; ++i) {
    const ApeSample& s = samples[static_cast<size_t>(i)];
    for (int k = 0; k < 2; ++k) {
      // Stride-4 heatmap pixels, pixels as areas: (x + 0.5) / 4 - 0.5.
      EXPECT_NEAR(Scalar(batch.detector_centres[i][k]), (s.detector_centre_px(k) + 0.5) / 4 - 0.5,
                  kFloatTolerance);
      EXPECT_NEAR(Scalar(batch.origin_centres[i][k]), (s.origin_in_crop_px(k) + 0.5) / 4 - 0.5,
                  kFloatTolerance);
    }
    EXPECT_NEAR(Scalar(batch.detector_sizes[i][0]), s.detector_size_px.x() / 64.0, kFloatTolerance);
    EXPECT_NEAR(Scalar(batch.detector_sizes[i][1]), s.detector_size_px.y() / 48.0, kFloatTolerance);
    EXPECT_NEAR(Scalar(batch.depths[i]), s.normalised_depth, kFloatTolerance);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(Scalar(batch.rotations[i][r][c]), s.rotation_target(r, c), kFloatTolerance);
      }
    }
    // The images are the samples' own (first pixel, R channel of BGR index 2).
    EXPECT_NEAR(Scalar(batch.crops[i][0][5][7]),
                (s.crop.at<cv::Vec3b>(5, 7)[2] / 255.0 - 0.5) / 0.25, kFloatTolerance);
    EXPECT_NEAR(Scalar(batch.rotation_crops[i][1][0][7]), -2.0, kFloatTolerance);  // Row 0 black.
    EXPECT_NEAR(Scalar(batch.detector_images[i][2][40][60]),
                (s.detector_image.at<cv::Vec3b>(40, 60)[0] / 255.0 - 0.5) / 0.25, kFloatTolerance);
  }
  const ApeBatch moved = batch.To(kCpu);
  EXPECT_TRUE(torch::equal(moved.rotations, batch.rotations));
  EXPECT_THAT(MessageOf<std::invalid_argument>([&config] { CollateApeSamples({}, config); }),
              HasSubstr("no samples"));
}

// ---------------------------------------------------------------------------------------------
// Losses

// The loss definitions documented on ApeLosses: the heatmap loss is 1000 x the mean of
// (prediction - target)^2 (1 + 20 target); the detector adds 10 x the box-size L1.
constexpr double kHeatmapScale = 1000.0;
constexpr double kPeakWeight = 20.0;
constexpr double kBoxSizeWeight = 10.0;

// exp(-((x - cx)^2 + (y - cy)^2) / (2 sigma^2)) at pixel (x, y).
double Gaussian(int x, int y, double cx, double cy, double sigma) {
  return std::exp(-((x - cx) * (x - cx) + (y - cy) * (y - cy)) / (2 * sigma * sigma));
}

// The heatmap loss of `heatmaps` [B, >=1, h, w] channel 0 against Gaussians at `centres` [B, 2].
double HeatmapLoss(const torch::Tensor& heatmaps, const torch::Tensor& centres, double sigma) {
  const torch::Tensor h = heatmaps.to(torch::kFloat64);
  double sum = 0.0;
  int64_t count = 0;
  for (int64_t b = 0; b < h.size(0); ++b) {
    const double cx = Scalar(centres[b][0]), cy = Scalar(centres[b][1]);
    for (int y = 0; y < h.size(2); ++y) {
      for (int x = 0; x < h.size(3); ++x) {
        const double target = Gaussian(x, y, cx, cy, sigma);
        const double e = Scalar(h[b][0][y][x]) - target;
        sum += e * e * (1.0 + kPeakWeight * target);
        ++count;
      }
    }
  }
  return kHeatmapScale * sum / static_cast<double>(count);
}

TEST_F(ApeNetworkTest, LossesMatchAnIndependentComputationAndTheirWeightedSum) {
  const ApeNetworkConfig config = TinyConfig();
  ApeNetwork network(config);
  // Eval mode: batch norm uses its running statistics, so calling the networks again below
  // gives the same outputs as inside ComputeApeLosses.
  network->eval();
  const ApeBatch batch = CollateApeSamples(SyntheticSamples(config, 4, 9), config);
  const ApeLossWeights weights{0.7, 1.9, 2.3, 0.4, 1.3};
  const ApeLosses losses = ComputeApeLosses(*network, batch, weights);
  for (const torch::Tensor& t : {losses.detector, losses.position, losses.depth, losses.box,
                                 losses.rotation, losses.total}) {
    EXPECT_EQ(t.dim(), 0);
    EXPECT_TRUE(std::isfinite(Scalar(t)));
    EXPECT_GE(Scalar(t), 0.0);
  }
  EXPECT_NEAR(Scalar(losses.total),
              0.7 * Scalar(losses.position) + 1.9 * Scalar(losses.depth) +
                  2.3 * Scalar(losses.rotation) + 0.4 * Scalar(losses.detector) +
                  1.3 * Scalar(losses.box),
              kFloatTolerance * Scalar(losses.total));

  torch::NoGradGuard no_grad;
  const double sigma = config.heatmap_sigma;
  // Position: the heatmap loss, summed over both stacks.
  const std::vector<torch::Tensor> position = network->ForwardPosition(batch.crops);
  const double position_loss = HeatmapLoss(position[0], batch.origin_centres, sigma) +
                               HeatmapLoss(position[1], batch.origin_centres, sigma);
  EXPECT_NEAR(Scalar(losses.position), position_loss, kFloatTolerance * position_loss);
  EXPECT_TRUE(torch::equal(losses.position_heatmaps, position[1]));
  // Detector: heatmap term plus the L1 error of the box size read at the centre's cell.
  const torch::Tensor detector = network->ForwardDetector(batch.detector_images).back();
  double size_error = 0.0;
  for (int64_t b = 0; b < 4; ++b) {
    const int64_t cx = std::lround(Scalar(batch.detector_centres[b][0]));
    const int64_t cy = std::lround(Scalar(batch.detector_centres[b][1]));
    for (int k = 0; k < 2; ++k) {
      size_error +=
          std::abs(Scalar(detector[b][1 + k][cy][cx]) - Scalar(batch.detector_sizes[b][k]));
    }
  }
  const double detector_loss =
      HeatmapLoss(detector, batch.detector_centres, sigma) + kBoxSizeWeight * size_error / 8;
  EXPECT_NEAR(Scalar(losses.detector), detector_loss, kFloatTolerance * detector_loss);
  // Depth: MSE of the normalised depth predicted from crop + final heatmap.
  const torch::Tensor depth = network->ForwardDepth(batch.crops, position[1]);
  EXPECT_TRUE(torch::allclose(losses.predicted_depths, depth.select(1, 0)));
  double depth_loss = 0.0;
  for (int64_t b = 0; b < 4; ++b) {
    depth_loss += std::pow(Scalar(depth[b][0]) - Scalar(batch.depths[b]), 2) / 4;
  }
  EXPECT_NEAR(Scalar(losses.depth), depth_loss, kFloatTolerance * depth_loss);
  // Box: 10 x the L1 error of outputs 1-4 against the encoded box in the crop.
  EXPECT_TRUE(torch::allclose(losses.predicted_boxes, depth.narrow(1, 1, 4)));
  double box_error = 0.0;
  for (int64_t b = 0; b < 4; ++b) {
    const Eigen::Vector4d target = EncodeCropBox(
        SyntheticSamples(config, 4, 9)[static_cast<size_t>(b)].box_in_crop, config.crop_size_px);
    for (int k = 0; k < 4; ++k) box_error += std::abs(Scalar(depth[b][1 + k]) - target[k]) / 16;
  }
  EXPECT_NEAR(Scalar(losses.box), kBoxSizeWeight * box_error, kFloatTolerance * 10 * box_error);
  // Rotation: mean geodesic angle.
  const torch::Tensor R = network->ForwardRotation(batch.rotation_crops).to(torch::kFloat64);
  EXPECT_TRUE(torch::allclose(losses.predicted_rotations.to(torch::kFloat64), R));
  double angle = 0.0;
  for (int64_t b = 0; b < 4; ++b) {
    Eigen::Matrix3d predicted, truth;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) {
        predicted(r, c) = Scalar(R[b][r][c]);
        truth(r, c) = Scalar(batch.rotations[b][r][c]);
      }
    }
    angle +=
        geometry::GeodesicAngle(geometry::ProjectToSO3(predicted), geometry::ProjectToSO3(truth)) /
        4;
  }
  // acos near 0 or pi amplifies float error; these random pairs are far from both.
  EXPECT_NEAR(Scalar(losses.rotation), angle, 1e-3);
}

TEST_F(ApeNetworkTest, DepthLossDoesNotTrainThePositionNetwork) {
  const ApeNetworkConfig config = TinyConfig();
  ApeNetwork network(config);
  const ApeBatch batch = CollateApeSamples(SyntheticSamples(config, 2, 3), config);
  const ApeLosses losses = ComputeApeLosses(*network, batch, ApeLossWeights{});
  losses.depth.backward();
  const auto gradient_norm = [&network](const std::string& prefix) {
    double sum = 0.0;
    for (const auto& item : network->named_parameters()) {
      if (item.key().rfind(prefix, 0) == 0 && item.value().grad().defined()) {
        sum += Scalar(item.value().grad().abs().sum());
      }
    }
    return sum;
  };
  EXPECT_EQ(gradient_norm("position."), 0.0);
  EXPECT_GT(gradient_norm("depth."), 0.0);
}

// ---------------------------------------------------------------------------------------------
// Training

TEST_F(ApeNetworkTest, OverfitsATinyBatch) {
  const ApeNetworkConfig config = TinyConfig();
  ApeNetwork network(config);
  network->train();
  const ApeBatch batch = CollateApeSamples(SyntheticSamples(config, 4, 17), config);
  const ApeLossWeights weights;
  torch::optim::Adam optimizer(network->parameters(), torch::optim::AdamOptions(1e-3));
  double first_total = 0.0, first_rotation = 0.0;
  ApeLosses losses;
  constexpr int kSteps = 150;
  for (int step = 0; step < kSteps; ++step) {
    optimizer.zero_grad();
    losses = ComputeApeLosses(*network, batch, weights);
    if (step == 0) {
      first_total = Scalar(losses.total);
      first_rotation = Scalar(losses.rotation);
    }
    losses.total.backward();
    optimizer.step();
  }
  const double total = Scalar(losses.total);
  const double rotation = Scalar(losses.rotation);
  RecordProperty("first_total", std::to_string(first_total));
  RecordProperty("last_total", std::to_string(total));
  RecordProperty("first_rotation_rad", std::to_string(first_rotation));
  RecordProperty("last_rotation_rad", std::to_string(rotation));
  EXPECT_TRUE(std::isfinite(total));
  EXPECT_LT(total, 0.2 * first_total) << "first " << first_total;
  // Four random targets start ~2 rad (the mean angle of random rotations) from the
  // output; see kRotationBound_rad for the end.
  EXPECT_GT(first_rotation, 1.0);
  EXPECT_LT(rotation, kRotationBound_rad) << "first " << first_rotation;
}

// ---------------------------------------------------------------------------------------------
// Checkpoints

TEST_F(ApeNetworkTest, CheckpointRoundTripGivesIdenticalOutputs) {
  const ApeNetworkConfig config = TinyConfig();
  const ApeBatch batch = CollateApeSamples(SyntheticSamples(config, 2, 21), config);
  ApeNetwork trained(config);
  {
    // A few steps, so weights and batch-norm statistics differ from any initialisation.
    trained->train();
    torch::optim::Adam optimizer(trained->parameters(), torch::optim::AdamOptions(1e-3));
    for (int step = 0; step < 3; ++step) {
      optimizer.zero_grad();
      ComputeApeLosses(*trained, batch, ApeLossWeights{}).total.backward();
      optimizer.step();
    }
  }
  trained->eval();
  const TempDir dir;
  learn::CheckpointManifest manifest;
  manifest.model = "ape";
  manifest.config = ToJson(config);
  learn::SaveCheckpoint(dir / "model", *trained, nullptr, manifest);

  learn::SeedTorch(99);
  const learn::CheckpointManifest read = learn::ReadCheckpointManifest(dir / "model");
  ApeNetwork loaded(
      ApeNetworkConfigFromJson(read.config, "manifest.json", ApeNetworkPreset("cpu")));
  loaded->eval();
  torch::NoGradGuard no_grad;
  const auto outputs = [&batch](ApeNetwork& net) {
    std::vector<torch::Tensor> out = net->ForwardDetector(batch.detector_images);
    const std::vector<torch::Tensor> position = net->ForwardPosition(batch.crops);
    out.insert(out.end(), position.begin(), position.end());
    out.push_back(net->ForwardDepth(batch.crops, position.back()));
    out.push_back(net->ForwardRotation(batch.rotation_crops));
    return out;
  };
  const std::vector<torch::Tensor> expected = outputs(trained);
  std::vector<torch::Tensor> before = outputs(loaded);
  ASSERT_EQ(before.size(), expected.size());
  for (size_t i = 0; i < expected.size(); ++i) {
    EXPECT_FALSE(torch::equal(before[i], expected[i])) << "output " << i << " before loading";
  }
  learn::LoadCheckpoint(dir / "model", *loaded, nullptr);
  const std::vector<torch::Tensor> after = outputs(loaded);
  for (size_t i = 0; i < expected.size(); ++i) {
    EXPECT_TRUE(torch::equal(after[i], expected[i])) << "output " << i;
  }
}

}  // namespace
}  // namespace graspose::rigid
