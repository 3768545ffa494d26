// The APE pose network (thesis 4.1, Figure 4.1) in libtorch: detector, position (stacked
// hourglass), depth (ResNet, 4 channels) and rotation (ResNet + SVD layer) networks, batches
// of training samples as tensors, and the total loss alpha L2D + beta Ldepth + gamma Lrot +
// delta Ldet. See ape_config.h for what each network sees and predicts.
//
// Image tensors are [B, 3, H, W] float32 in RGB order, normalised as (v / 255 - 0.5) / 0.25.
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/pimpl.h>
#include <torch/types.h>

#include <opencv2/core.hpp>
#include <vector>

#include "graspose/geometry/box.h"
#include "graspose/learn/hourglass.h"
#include "graspose/learn/resnet.h"
#include "graspose/rigid/ape/ape_config.h"
#include "graspose/rigid/ape/ape_data.h"

namespace graspose::rigid {

/// One box the detector proposes, in detector-input pixels.
struct DetectorBox {
  /// Centred on the centre heatmap's sub-pixel peak, with the width and height read at the
  /// peak's cell (fractions of the detector input, kept within [1/64, 1]).
  geometry::Box2 box;
  /// The peak's raw heatmap value.
  double peak = 0.0;
  /// False when the peak is not finite (a diverged network).
  bool valid = false;
};

/// Decodes a detector output [B, 3, h, w] (one stack, any device) into one box per sample.
std::vector<DetectorBox> DecodeDetectorBoxes(const torch::Tensor& output,
                                             const ApeNetworkConfig& config);

/// The four networks. Module names: "detector", "position", "depth", "rotation".
class ApeNetworkImpl : public torch::nn::Module {
 public:
  /// Throws std::invalid_argument if `config` is invalid.
  explicit ApeNetworkImpl(const ApeNetworkConfig& config);

  /// Detector: images [B, 3, Hd, Wd] -> per stack [B, 3, Hd / 4, Wd / 4]: channel 0 the raw
  /// centre heatmap, channels 1 and 2 the box width and height as fractions of Wd and Hd.
  std::vector<torch::Tensor> ForwardDetector(const torch::Tensor& images);
  /// Position: crops [B, 3, S, S] -> per stack [B, 1, S / 4, S / 4] raw heatmaps.
  std::vector<torch::Tensor> ForwardPosition(const torch::Tensor& crops);
  /// Depth: crops [B, 3, S, S] and a heatmap [B, 1, S / 4, S / 4] (up-sampled to S and
  /// concatenated) -> [B, depth.num_outputs]: the normalised depth, then (with 5 outputs) the
  /// box in the crop as EncodeCropBox() writes it.
  torch::Tensor ForwardDepth(const torch::Tensor& crops, const torch::Tensor& heatmap);
  /// Rotation: masked crops [B, 3, S, S] -> [B, 3, 3] rotations (SVD layer).
  torch::Tensor ForwardRotation(const torch::Tensor& rotation_crops);

  const ApeNetworkConfig& config() const { return config_; }

 private:
  ApeNetworkConfig config_;
  learn::StackedHourglass detector_{nullptr};
  learn::StackedHourglass position_{nullptr};
  learn::ResNet depth_{nullptr};
  learn::ResNet rotation_{nullptr};
};
TORCH_MODULE(ApeNetwork);

/// A batch of samples as tensors (all on one device).
struct ApeBatch {
  torch::Tensor detector_images;   ///< [B, 3, Hd, Wd]
  torch::Tensor detector_centres;  ///< [B, 2] box centres in detector-heatmap pixels
  torch::Tensor detector_sizes;    ///< [B, 2] box width, height as fractions of Wd, Hd
  torch::Tensor crops;             ///< [B, 3, S, S]
  torch::Tensor rotation_crops;    ///< [B, 3, S, S]
  torch::Tensor origin_centres;    ///< [B, 2] object origin in position-heatmap pixels
  torch::Tensor depths;            ///< [B] normalised depth
  torch::Tensor boxes;             ///< [B, 4] EncodeCropBox() of the box in the crop
  torch::Tensor rotations;         ///< [B, 3, 3] rotation targets

  /// Number of samples.
  int64_t size() const { return crops.size(0); }
  /// The batch on `device`.
  ApeBatch To(const c10::Device& device) const;
  /// Samples [begin, end) (views of this batch's tensors). Throws std::invalid_argument unless
  /// 0 <= begin < end <= size().
  ApeBatch Slice(int64_t begin, int64_t end) const;
};

/// Stacks samples (made with `config`) into a batch on the CPU. Throws std::invalid_argument
/// for an empty list.
ApeBatch CollateApeSamples(const std::vector<ApeSample>& samples, const ApeNetworkConfig& config);

/// The loss terms of one batch (scalars) and their weighted sum.
struct ApeLosses {
  /// Heatmap loss + 10 x box-size L1 (fractions), summed over stacks. The heatmap loss is
  /// 1000 x the mean of (prediction - target)^2 (1 + 20 target): a mean squared error that
  /// weighs the pixels at the peak as much as the background.
  torch::Tensor detector;
  torch::Tensor position;  ///< heatmap loss, summed over stacks
  torch::Tensor depth;     ///< MSE of the normalised depth
  /// 10 x L1 of the depth network's box outputs (EncodeCropBox); 0 without them.
  torch::Tensor box;
  torch::Tensor rotation;  ///< mean geodesic angle (rad)
  /// alpha position + beta depth + gamma rotation + delta detector + epsilon box
  torch::Tensor total;
  /// The detector's last stack [B, 3, Hd / 4, Wd / 4] (detached).
  torch::Tensor detector_output;
  /// The last stack's position heatmaps [B, 1, S / 4, S / 4] and the rotations [B, 3, 3].
  torch::Tensor position_heatmaps;
  torch::Tensor predicted_rotations;
  torch::Tensor predicted_depths;  ///< [B]
  torch::Tensor predicted_boxes;   ///< [B, 4] (EncodeCropBox), undefined without box outputs
};

/// Runs all four networks on `batch` and computes the losses. The depth network sees the
/// position network's final heatmap, detached (the thesis concatenates the heatmap with the
/// image; the position network learns from its own loss only).
ApeLosses ComputeApeLosses(ApeNetworkImpl& network, const ApeBatch& batch,
                           const ApeLossWeights& weights);

}  // namespace graspose::rigid
