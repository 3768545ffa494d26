#include "graspose/rigid/ape/ape_network.h"

#include <ATen/ATen.h>
#include <torch/nn/functional/loss.h>
#include <torch/nn/functional/upsampling.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "graspose/core/error.h"
#include "graspose/learn/heatmap.h"
#include "graspose/learn/image_tensor.h"
#include "graspose/learn/rotation_layers.h"

namespace graspose::rigid {
namespace {

namespace F = torch::nn::functional;

// Heatmap MSE is tiny (most target pixels are 0): this brings it to order 1.
constexpr double kHeatmapLossScale = 1000.0;
// Pixels near a peak weigh 1 + kPeakWeight * target: with a 1-pixel Gaussian on a 16 x 16 or
// 32 x 24 map the peak covers ~2% of the pixels, and a plain MSE is minimised early by
// predicting zeros everywhere; this weighting balances peak and background.
constexpr double kPeakWeight = 20.0;
// The box-size L1 (fractions of the detector input, ~0.1-0.5) against the heatmap term.
constexpr double kBoxSizeWeight = 10.0;

torch::Tensor HeatmapLoss(const torch::Tensor& predicted, const torch::Tensor& target) {
  return kHeatmapLossScale * ((predicted - target).square() * (1.0 + kPeakWeight * target)).mean();
}

torch::Tensor Vector2Tensor(const std::vector<Eigen::Vector2d>& values) {
  torch::Tensor out = torch::empty({static_cast<int64_t>(values.size()), 2}, torch::kFloat32);
  auto a = out.accessor<float, 2>();
  for (size_t i = 0; i < values.size(); ++i) {
    a[static_cast<int64_t>(i)][0] = static_cast<float>(values[i].x());
    a[static_cast<int64_t>(i)][1] = static_cast<float>(values[i].y());
  }
  return out;
}

}  // namespace

std::vector<DetectorBox> DecodeDetectorBoxes(const torch::Tensor& output,
                                             const ApeNetworkConfig& config) {
  const torch::Tensor maps = output.detach().cpu().to(torch::kFloat64);
  const learn::HeatmapPeaks peaks = learn::FindHeatmapPeaks(maps.narrow(1, 0, 1));
  auto xy = peaks.xy.accessor<double, 3>();
  auto value = peaks.value.accessor<double, 2>();
  auto m = maps.accessor<double, 4>();
  std::vector<DetectorBox> boxes(static_cast<size_t>(maps.size(0)));
  for (int64_t i = 0; i < maps.size(0); ++i) {
    DetectorBox& out = boxes[static_cast<size_t>(i)];
    const double px = xy[i][0][0];
    const double py = xy[i][0][1];
    out.peak = value[i][0];
    out.valid = std::isfinite(px) && std::isfinite(py);
    if (!out.valid) continue;
    const int64_t cx = std::clamp<int64_t>(std::lround(px), 0, maps.size(3) - 1);
    const int64_t cy = std::clamp<int64_t>(std::lround(py), 0, maps.size(2) - 1);
    // The detector always proposes its best box (the peak says how sure it is); a size the
    // network got wrong is kept within [1/64, 1] of the input.
    const double width = std::clamp(m[i][1][cy][cx], 1.0 / 64.0, 1.0) * config.detector_width_px;
    const double height = std::clamp(m[i][2][cy][cx], 1.0 / 64.0, 1.0) * config.detector_height_px;
    const Eigen::Vector2d centre = HeatmapToInputPixels(Eigen::Vector2d(px, py));
    out.box = geometry::Box2{centre.x() - 0.5 * width, centre.y() - 0.5 * height,
                             centre.x() + 0.5 * width, centre.y() + 0.5 * height};
  }
  return boxes;
}

ApeNetworkImpl::ApeNetworkImpl(const ApeNetworkConfig& config) : config_(config) {
  config_.ValidateOrThrow();
  detector_ = register_module("detector", learn::StackedHourglass(config_.detector));
  position_ = register_module("position", learn::StackedHourglass(config_.position));
  depth_ = register_module("depth", learn::ResNet(config_.depth));
  rotation_ = register_module("rotation", learn::ResNet(config_.rotation));
}

std::vector<torch::Tensor> ApeNetworkImpl::ForwardDetector(const torch::Tensor& images) {
  return detector_->forward(images);
}

std::vector<torch::Tensor> ApeNetworkImpl::ForwardPosition(const torch::Tensor& crops) {
  return position_->forward(crops);
}

torch::Tensor ApeNetworkImpl::ForwardDepth(const torch::Tensor& crops,
                                           const torch::Tensor& heatmap) {
  const torch::Tensor up =
      F::interpolate(heatmap, F::InterpolateFuncOptions()
                                  .size(std::vector<int64_t>{crops.size(2), crops.size(3)})
                                  .mode(torch::kBilinear)
                                  .align_corners(false));
  return depth_->forward(torch::cat({crops, up}, 1));
}

torch::Tensor ApeNetworkImpl::ForwardRotation(const torch::Tensor& rotation_crops) {
  return learn::SvdOrthogonalize(rotation_->forward(rotation_crops));
}

ApeBatch ApeBatch::To(const c10::Device& device) const {
  ApeBatch out;
  out.detector_images = detector_images.to(device);
  out.detector_centres = detector_centres.to(device);
  out.detector_sizes = detector_sizes.to(device);
  out.crops = crops.to(device);
  out.rotation_crops = rotation_crops.to(device);
  out.origin_centres = origin_centres.to(device);
  out.depths = depths.to(device);
  out.boxes = boxes.to(device);
  out.rotations = rotations.to(device);
  return out;
}

ApeBatch ApeBatch::Slice(int64_t begin, int64_t end) const {
  GRASPOSE_CHECK_ARG(
      begin >= 0 && begin < end && end <= size(),
      "ApeBatch::Slice: [" << begin << ", " << end << ") is not a part of a batch of " << size());
  const auto part = [&](const torch::Tensor& tensor) {
    return tensor.defined() ? tensor.narrow(0, begin, end - begin) : tensor;
  };
  ApeBatch out;
  out.detector_images = part(detector_images);
  out.detector_centres = part(detector_centres);
  out.detector_sizes = part(detector_sizes);
  out.crops = part(crops);
  out.rotation_crops = part(rotation_crops);
  out.origin_centres = part(origin_centres);
  out.depths = part(depths);
  out.boxes = part(boxes);
  out.rotations = part(rotations);
  return out;
}

ApeBatch CollateApeSamples(const std::vector<ApeSample>& samples, const ApeNetworkConfig& config) {
  GRASPOSE_CHECK_ARG(!samples.empty(), "CollateApeSamples: no samples");
  const c10::Device cpu(c10::DeviceType::CPU);
  std::vector<cv::Mat> detector_images, crops, rotation_crops;
  std::vector<Eigen::Vector2d> detector_centres, detector_sizes, origins;
  const int64_t batch = static_cast<int64_t>(samples.size());
  torch::Tensor depths = torch::empty({batch}, torch::kFloat32);
  torch::Tensor rotations = torch::empty({batch, 3, 3}, torch::kFloat32);
  torch::Tensor boxes = torch::empty({batch, 4}, torch::kFloat32);
  auto d = depths.accessor<float, 1>();
  auto bx = boxes.accessor<float, 2>();
  auto r = rotations.accessor<float, 3>();
  for (int64_t i = 0; i < batch; ++i) {
    const ApeSample& sample = samples[static_cast<size_t>(i)];
    detector_images.push_back(sample.detector_image);
    crops.push_back(sample.crop);
    rotation_crops.push_back(sample.rotation_crop);
    detector_centres.push_back(InputToHeatmapPixels(sample.detector_centre_px));
    detector_sizes.push_back(
        Eigen::Vector2d(sample.detector_size_px.x() / config.detector_width_px,
                        sample.detector_size_px.y() / config.detector_height_px));
    origins.push_back(InputToHeatmapPixels(sample.origin_in_crop_px));
    d[i] = static_cast<float>(sample.normalised_depth);
    const Eigen::Vector4d box = EncodeCropBox(sample.box_in_crop, config.crop_size_px);
    for (int k = 0; k < 4; ++k) bx[i][k] = static_cast<float>(box[k]);
    for (int row = 0; row < 3; ++row) {
      for (int col = 0; col < 3; ++col) {
        r[i][row][col] = static_cast<float>(sample.rotation_target(row, col));
      }
    }
  }
  ApeBatch out;
  out.detector_images = learn::ImagesToTensor(detector_images, cpu);
  out.detector_centres = Vector2Tensor(detector_centres);
  out.detector_sizes = Vector2Tensor(detector_sizes);
  out.crops = learn::ImagesToTensor(crops, cpu);
  out.rotation_crops = learn::ImagesToTensor(rotation_crops, cpu);
  out.origin_centres = Vector2Tensor(origins);
  out.depths = depths;
  out.boxes = boxes;
  out.rotations = rotations;
  return out;
}

ApeLosses ComputeApeLosses(ApeNetworkImpl& network, const ApeBatch& batch,
                           const ApeLossWeights& weights) {
  const ApeNetworkConfig& config = network.config();
  ApeLosses losses;

  // Detector: centre heatmap + box size read at the true centre's cell.
  {
    const std::vector<torch::Tensor> outputs = network.ForwardDetector(batch.detector_images);
    const int64_t h = outputs.back().size(2);
    const int64_t w = outputs.back().size(3);
    const torch::Tensor target =
        learn::RenderGaussianHeatmaps(batch.detector_centres, h, w, config.heatmap_sigma);
    const torch::Tensor cell_x = batch.detector_centres.select(1, 0).round().clamp(0, w - 1);
    const torch::Tensor cell_y = batch.detector_centres.select(1, 1).round().clamp(0, h - 1);
    const torch::Tensor flat = (cell_y * w + cell_x).to(torch::kLong);
    torch::Tensor loss = torch::zeros({}, target.options());
    for (const torch::Tensor& output : outputs) {
      loss = loss + HeatmapLoss(output.narrow(1, 0, 1), target);
      const torch::Tensor sizes = output.narrow(1, 1, 2).flatten(2);  // [B, 2, h * w]
      const torch::Tensor at_centre =
          sizes.gather(2, flat.view({-1, 1, 1}).expand({-1, 2, 1})).squeeze(2);
      loss = loss + kBoxSizeWeight * F::l1_loss(at_centre, batch.detector_sizes);
    }
    losses.detector = loss;
    losses.detector_output = outputs.back().detach();
  }

  // Position heatmaps, depth from the final heatmap, rotation.
  {
    const std::vector<torch::Tensor> outputs = network.ForwardPosition(batch.crops);
    const torch::Tensor target = learn::RenderGaussianHeatmaps(
        batch.origin_centres, outputs.back().size(2), outputs.back().size(3), config.heatmap_sigma);
    torch::Tensor loss = torch::zeros({}, target.options());
    for (const torch::Tensor& output : outputs) {
      loss = loss + HeatmapLoss(output, target);
    }
    losses.position = loss;
    losses.position_heatmaps = outputs.back().detach();
  }
  const torch::Tensor depth_outputs = network.ForwardDepth(batch.crops, losses.position_heatmaps);
  losses.predicted_depths = depth_outputs.select(1, 0);
  losses.depth = F::mse_loss(losses.predicted_depths, batch.depths);
  if (depth_outputs.size(1) == 5) {
    losses.predicted_boxes = depth_outputs.narrow(1, 1, 4);
    losses.box = kBoxSizeWeight * F::l1_loss(losses.predicted_boxes, batch.boxes);
  } else {
    losses.box = torch::zeros({}, losses.depth.options());
  }
  losses.predicted_rotations = network.ForwardRotation(batch.rotation_crops);
  losses.rotation = learn::GeodesicLoss(losses.predicted_rotations, batch.rotations);
  losses.total = weights.alpha * losses.position + weights.beta * losses.depth +
                 weights.gamma * losses.rotation + weights.delta * losses.detector +
                 weights.epsilon * losses.box;
  return losses;
}

}  // namespace graspose::rigid
